"""The air spring on its own: the test rig (``rig``: dynamic stiffness and loss angle) and the calibration
of the unit against the tested spring (``calibration``)."""
