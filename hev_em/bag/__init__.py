"""rosbag2-compatible MCAP bags: schemas, a writer and a reader, without importing rclpy.

Profile ``ros2``, ``ros2msg`` schemas with their dependency definitions, ``cdr`` messages,
channel metadata ``offered_qos_profiles``, and a rosbag2 ``metadata.yaml`` for bag directories.
"""

from hev_em.bag.qos import QosProfile, parse_qos_profiles, qos_profiles_yaml, render_qos_profiles
from hev_em.bag.reader import BagError, BagReader
from hev_em.bag.schema import SchemaError, schema_text
from hev_em.bag.writer import BagWriter

__all__ = [
    "BagError",
    "BagReader",
    "BagWriter",
    "QosProfile",
    "SchemaError",
    "parse_qos_profiles",
    "qos_profiles_yaml",
    "render_qos_profiles",
    "schema_text",
]
