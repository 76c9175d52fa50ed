"""Evaluation: the paper's metrics (`metrics`), benchmarks and regression suites."""
