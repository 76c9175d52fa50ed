"""`simstairs regress`: the known-geometry regression suite; exit code 1 when a case or a
mean target is outside its tolerance."""

from __future__ import annotations

from pathlib import Path

from simstairs.eval.failures import format_failures, run_failures
from simstairs.eval.kinds import format_kind_cases, run_kind_cases
from simstairs.eval.regress import RegressConfig, format_report, run_suite
from simstairs.io.files import ensure_out_dir, write_json


def run(cfg: RegressConfig, progress: bool = True) -> int:
    out = ensure_out_dir(cfg.out)
    res = run_suite(cfg, progress=progress)
    report = format_report(res)
    if cfg.kinds.enabled:
        kinds = run_kind_cases(cfg.kinds, cfg.n_points, cfg.backend, cfg.modeling,
                               cfg.min_visible_points, progress=progress)
        res["kinds"] = kinds
        res["ok"] = res["ok"] and kinds["ok"]
        report += ("\n\nOther stair kinds (perfect labels, sampled ascending views, gated on "
                   f"HE <= {1000 * cfg.kinds.case_HE_m:.0f} mm):\n\n" + format_kind_cases(kinds))
    if cfg.failures.enabled:
        fail = run_failures(cfg.failures, progress=progress)
        res["failures"] = fail
        res["ok"] = res["ok"] and fail["ok"]
        report += ("\n\nFailure-mode suite (corrupted perfect labels, sampled views):\n\n"
                   + format_failures(fail) + "\n\n"
                   + f"failure-mode suite: {'within' if fail['ok'] else 'OUTSIDE'} the "
                     f"targets of the gated kinds {list(cfg.failures.gate)} "
                     f"(sensors {list(cfg.failures.gate_sensors)})")
    print(report)
    write_json(Path(out) / "regress.json", res)
    (Path(out) / "regress.md").write_text(report + "\n")
    print(f"\nwrote {out / 'regress.json'} and {out / 'regress.md'}: "
          f"{'all within tolerance' if res['ok'] else 'OUTSIDE TOLERANCE'}")
    return 0 if res["ok"] else 1
