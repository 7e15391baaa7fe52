"""Fakes of the rig's devices for tests and benchmarks, one module per device: the Arduino
(:mod:`.arduino`, the real serial protocol over a pseudo-terminal) and the HBK PMX amplifier
(:mod:`.pmx`, its ASCII command interface on 127.0.0.1). Both measure the one rig plant,
:class:`~tdcr_driver.plant.RigPlant`, shared between their threads by :mod:`.shared_plant`.
The driver opens them as it opens the real devices: the fake Arduino's pty path,
``socket://127.0.0.1:<port>`` for the PMX."""
