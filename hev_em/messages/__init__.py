"""The hev_em graph's topics and message fields as plain data (no ROS import).

`topics` names each topic with its message type and QoS; `fields` maps the core objects to
the fields of their messages. The nodes fill ROS messages from these tables, the offline
recorder and `hev-em compare` read and write bag dicts with them.
"""
