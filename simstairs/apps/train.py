"""`simstairs train`: see simstairs.nn.train."""

from simstairs.nn.train import TrainConfig  # noqa: F401
from simstairs.nn.train import train as run  # noqa: F401
