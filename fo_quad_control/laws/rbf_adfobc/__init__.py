"""RBF-ADFOBC (Sections 3-4): config, the batched loops on the compiled kernel, the one-run loops.

Importing this package registers the law as ``rbf_adfobc``.
"""

from fo_quad_control.config import BatchError
from fo_quad_control.laws.rbf_adfobc.batch import Channel, RBFAttitudeBatch, RBFBatchLoop, RBFPositionBatch
from fo_quad_control.laws.rbf_adfobc.config import RBFADFOBCConfig
from fo_quad_control.laws.rbf_adfobc.loops import RBFAttitude, RBFPosition

__all__ = ["RBFADFOBCConfig", "RBFPosition", "RBFAttitude", "Channel", "RBFBatchLoop", "RBFPositionBatch",
           "RBFAttitudeBatch", "BatchError"]
