"""MCAP recording core: write and read ROS 2 bags as rosbag2 does, without ROS.

- :class:`BagWriter` writes serialized (CDR) messages to MCAP (profile ros2, full
  ros2msg schemas, QoS and type hashes, zstd chunks, statistics, rosbag2 metadata); a
  failed write (full disk) closes the file valid and raises :class:`BagWriteFailed`.
- :func:`read_bag` reads a bag, also a damaged one (with a :class:`BagDamagedWarning`
  that says what was lost); :func:`recover_bag` rewrites a damaged bag complete.
- :class:`MessageDecoder` decodes messages from the schemas embedded in the file.
- :func:`message_class` is the generated Python class of an installed type (imported
  when called), for the nodes.

The rclpy side (subscriptions, replay publishers) lives in ``suspension_control.nodes``.
"""
from .definitions import (MessageDefinition, UnknownMessageTypeError, lookup_definition, message_class,
                          normalize_type_name)
from .qos import QosProfile, qos_profiles_from_yaml, qos_profiles_to_yaml
from .reader import Bag, BagDamagedWarning, BagReadError, MessageDecoder, RawMessage, TopicInfo, read_bag
from .recover import recover_bag
from .writer import (BagSummary, BagWriteError, BagWriteFailed, BagWriter, describe_write_error, header_stamp_ns,
                     write_bag)

__all__ = [
    "Bag", "BagDamagedWarning", "BagReadError", "BagSummary", "BagWriteError", "BagWriteFailed", "BagWriter",
    "MessageDecoder", "MessageDefinition", "QosProfile", "RawMessage", "TopicInfo",
    "UnknownMessageTypeError", "describe_write_error", "header_stamp_ns", "lookup_definition", "message_class",
    "normalize_type_name",
    "qos_profiles_from_yaml", "qos_profiles_to_yaml", "read_bag", "recover_bag", "write_bag",
]
