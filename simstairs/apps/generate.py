"""`simstairs generate`: see simstairs.dataset.generate."""

from simstairs.dataset.generate import GenerateConfig, run  # noqa: F401
