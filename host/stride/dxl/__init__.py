"""Dynamixel Protocol 2.0 on the host: packet codec (protocol), control tables per model
(control_table), a stateful X-series servo emulator with motion backends (servo, motion),
the emulated bus with fault injection (bus, faults) and its PTY/TCP server (server)."""
