"""The host side of the Stride host link: the message catalogue (cantools over
firmware/protocol/stride.dbc), serial framing, transports (serial, TCP, python-can) and the
client the `stride console` and scripting commands use. See docs/protocol.md."""
