"""OOGNet (thesis 4.4): two-stream RGB-D backbone, RPN, class/box/grasp heads, joint loss."""

from oognet.model.export import load_oognet, save_oognet
from oognet.model.model import OOGNet, oognet
from oognet.model.targets import GraspCoder, TargetStats, fit_target_stats

__all__ = ["GraspCoder", "OOGNet", "TargetStats", "fit_target_stats", "load_oognet", "oognet",
           "save_oognet"]
