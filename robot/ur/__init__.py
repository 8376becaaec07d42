"""The UR5e over plain sockets (no RTDE): wire formats of the primary/secondary and
real-time interfaces (:mod:`robot.ur.primary`, :mod:`robot.ur.realtime`).

Byte layouts follow ``../shared/reference/ur-protocol.md`` (PolyScope 5.x, e-Series):
everything is big-endian; parsers read the prefix they know and skip the rest by the
size fields, so newer firmware with longer packages still parses.
"""
