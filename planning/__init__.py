"""The REMP problem (cases, states, actions, costs) and its planners.

This package is pure: it imports no simulator, no sockets and no other remp-app
package. Its types are what perception produces and the robot backends consume.

Conventions: metres, radians, seconds; a state is an ``(n, 3)`` float array of
SE(2) poses ``[x, y, yaw]`` in the case's frame (the robot base frame), in the
case's object order; yaw is wrapped to (-pi, pi].
"""
