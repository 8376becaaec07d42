"""Robot backends behind one interface (:class:`robot.interface.Robot`).

``robot.registry.create_robot("sim", ...)`` picks a backend and imports it lazily, so
planning runs without PyBullet (or sockets) loaded.
"""
