"""`simstairs ablate`: see simstairs.nn.ablate."""

from simstairs.nn.ablate import AblateConfig, run  # noqa: F401
