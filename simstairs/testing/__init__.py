"""Fixtures with exact truth, for tests and benchmarks (numpy only).

- `synthetic`: analytic labelled stair clouds (`analytic_stair_cloud`): ideal treads, risers
  and floor sampled uniformly, optional Gaussian noise, with the exact rise, going, tread
  centres and correction; no sensor model (that is `simstairs.sensor`).

Installed with the package, so benchmarks/ and code outside tests/ (a bare checkout or an
installed simstairs) use the same fixtures as the tests.
"""
