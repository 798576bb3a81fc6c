"""rosbag2-compatible MCAP bags (docs/bag_format.md): ``ros2msg`` schemas with their
dependency definitions, a writer and a reader, without importing rclpy.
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
