"""`simstairs eval dataset=[PATH,...] segmenter=oracle|baseline`: see simstairs.eval.evaluate."""

from simstairs.eval.evaluate import EvalConfig, run  # noqa: F401
