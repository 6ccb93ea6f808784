"""The firmware: what would be flashed. One module per part (encoder decoding, current loop,
observers, depth loop, homing, detectors, faults, watchdog, parameters, the endpoint and the
board's link ports) and per concern of the axis (limits, fault actions, the PWM task, motion
supervision, grip, reporting, modes), composed by
:class:`~firmware_model.firmware.axis.Firmware`. It sees
the plant only as a microcontroller does: counter reads, ADC codes, a supply reading, a duty.
"""
