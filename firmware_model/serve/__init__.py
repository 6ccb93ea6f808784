"""The board behind a port: the embedded in-process board for ``connect("sim:")``
(:mod:`.embedded_board`), and the paced server behind the operating system's pty, TCP and
SLCAN ports (:mod:`.server`, :mod:`.os_ports`) for ``kirispoon sim``."""
