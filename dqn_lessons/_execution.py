"""Headless notebook execution that does not stall on a widget cell (jupyter/nbclient#312).

Why an executed ``widgets.interact`` cell sometimes blocks forever
-----------------------------------------------------------------

nbclient mimics a front end's Output widget (``nbclient/output_widget.py``, class
``OutputWidget``): every output that the kernel captures inside an Output widget (``interact``
draws its figure inside one) is answered with a ``comm_msg`` carrying the widget's new
``outputs``, sent on the client's *shell* socket (``OutputWidget.sync_state`` ->
``_publish_msg`` -> ``kernel_client.shell_channel.send``). That send happens in the task that
reads IOPub, while another task of the same client awaits the cell's ``execute_reply`` on that
same shell socket (``NotebookClient._async_poll_for_reply`` -> ``shell_channel.get_msg``, a
``zmq.asyncio`` poll).

jupyter_client's ``Session.send`` sends an asyncio socket's message through a *blocking shadow*
of it (``zmq.Socket.shadow(stream.underlying)``). ZeroMQ's socket file descriptor is edge
triggered: a send processes the socket's pending commands, among them the one announcing that a
message (here: the ``execute_reply``, which the kernel sends on shell while its last IOPub
outputs are still on their way) has arrived. pyzmq's asyncio socket re-checks ``ZMQ_EVENTS``
after each of *its own* sends and wakes a waiting poll; the blocking shadow does not. So when the
reply lands in the few milliseconds before the mimic's send (serialising a PNG makes that window
tens of ms), the reply sits in the socket, the descriptor never fires again, and the client waits:
forever with nbconvert's default ``timeout=None``, until the cell timeout otherwise, while the
kernel is idle. (Seen on stalled runs: the shell socket's ``ZMQ_EVENTS`` says a message is waiting,
a poll is registered, and one ``ZMQ_EVENTS`` read through the asyncio socket releases the client.)

Two ways out, both here:

* :class:`HeadlessClient` (for nbmake, the widget probe, a site build): an ``nbclient``
  ``NotebookClient`` without the Output-widget mimic, so nothing is ever sent on shell while a
  reply is awaited. What a widget draws while the notebook executes then lands in the cell's
  outputs (a figure check and a static site see it), not only in the saved widget state.
* :func:`patch_output_widget` (for Voila, whose page needs the mimic: the browser shows the Output
  widget's outputs from the kernel's state): keeps the mimic and re-checks the shell socket's
  events after each of its sends, as pyzmq does after its own.
"""

from __future__ import annotations

from typing import Any

import zmq
import zmq.asyncio
from nbclient import NotebookClient
from nbclient.output_widget import OutputWidget

__all__ = ["HeadlessClient", "patch_output_widget"]


class HeadlessClient(NotebookClient):
    """``NotebookClient`` without nbclient's Output-widget mimic (see the module docstring).

    Every output a cell produces, including what an ``interact`` draws inside its Output widget,
    is recorded in that cell's outputs; the client never sends a message on the shell channel
    while it waits for a reply there.

    >>> import nbformat
    >>> HeadlessClient(nbformat.v4.new_notebook()).widget_registry
    {}
    """

    def __init__(self, nb, km=None, **kw: Any) -> None:
        super().__init__(nb, km=km, **kw)
        self.widget_registry = {}


def _publish_and_recheck(self, msg_type, data=None, metadata=None, buffers=None, **keys) -> None:
    _original_publish(self, msg_type, data, metadata, buffers, **keys)
    socket = self.kernel_client.shell_channel.socket
    if isinstance(socket, zmq.asyncio.Socket):
        # zmq.asyncio's get(EVENTS) re-reads the socket's state and wakes a waiting poll when a
        # message arrived while the blocking send above processed the socket's commands.
        socket.get(zmq.EVENTS)


_original_publish = OutputWidget._publish_msg


def patch_output_widget() -> None:
    """Make nbclient's Output-widget mimic safe in this process (idempotent).

    After each ``comm_msg`` the mimic sends on the shell channel, the shell socket's events are
    re-read, so an ``execute_reply`` that arrived during the send is not left unnoticed.
    """
    OutputWidget._publish_msg = _publish_and_recheck


def main(argv: list[str] | None = None) -> None:
    """``python -m dqn_lessons._execution voila ARGS``: Voila with the safe Output mimic."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] != "voila":
        raise SystemExit("usage: python -m dqn_lessons._execution voila [voila arguments]")
    patch_output_widget()
    from voila.app import main as voila_main

    sys.argv = ["voila", *args[1:]]
    voila_main()


if __name__ == "__main__":
    main()
