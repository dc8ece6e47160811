"""The QoS of the sample topics (docs/interfaces.md), one definition for every node.

Measurements and force commands: reliable, keep-last 2000, volatile. 2000 is deeper than
any lockstep recorder window and than a 2 s stall at 1 kHz in real time.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SAMPLE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=2000,
                        durability=DurabilityPolicy.VOLATILE)
# The recorder's progress: the plant waits on the newest only; no history for late joiners
# (a stale count would let a plant run ahead).
PROGRESS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1,
                          durability=DurabilityPolicy.VOLATILE)
