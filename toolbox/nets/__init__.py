"""Function approximators in torch with a leading run dimension (batched independent networks).

Examples
--------
>>> from toolbox.nets import BatchedMLP
>>> BatchedMLP(4, 5, 6, 1).init_params()["W1"].shape
torch.Size([4, 6, 6])
>>> from toolbox.nets import make_net
>>> make_net("fnn", 2, 3, 1, n_rules=4).init_params()["c"].shape
torch.Size([2, 3, 4])
"""

from toolbox.nets.base import BatchedNet, MLPNet
from toolbox.nets.fuzzy import FNN, RNF, TSRNF
from toolbox.nets.mlp import BatchedMLP, Params, Quadratic
from toolbox.nets.registry import KINDS, make_net, net_options

__all__ = ["FNN", "KINDS", "RNF", "TSRNF", "BatchedMLP", "BatchedNet", "MLPNet", "Params",
           "Quadratic", "make_net", "net_options"]
