"""Suite-wide setup.

A shell starts a background job (``cmd &``, ``nohup``) with SIGINT ignored,
and an ignored signal stays ignored across ``exec``: every agr-plan process
the tests start would then ignore the Ctrl-C the signal tests send it, and
they would time out.  A handled signal is reset to its default on ``exec``,
so with Python's own handler here the children start as from a terminal."""

import signal

if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
