"""Drops a file on an X window the way a file manager does (the XDND protocol,
version 5, as a drag source), for the window tests.

usage: DISPLAY=:N python3 xdnd_drop.py WINDOW_ID X Y PATH

Needs python-xlib (.ci/run installs it).
"""

import sys
import time
import urllib.parse

from Xlib import X, Xatom, display
from Xlib.protocol import event


def main():
    target_id, x, y, path = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    d = display.Display()
    atom = lambda name: d.intern_atom(name)
    uri_list = atom("text/uri-list")
    selection = atom("XdndSelection")
    source = d.screen().root.create_window(0, 0, 1, 1, 0, X.CopyFromParent)
    source.set_selection_owner(selection, X.CurrentTime)
    target = d.create_resource_object("window", target_id)
    root = d.screen().root

    def send(name, data):
        ev = event.ClientMessage(
            window=target, client_type=atom(name), data=(32, data + [0] * (5 - len(data)))
        )
        target.send_event(ev, event_mask=0)
        d.flush()

    pos = root.translate_coords(target, x, y)
    screen_x, screen_y = pos.x, pos.y
    send("XdndEnter", [source.id, 5 << 24, uri_list, 0, 0])
    send("XdndPosition", [source.id, 0, (screen_x << 16) | screen_y, X.CurrentTime, atom("XdndActionCopy")])
    data = ("file://" + urllib.parse.quote(path) + "\r\n").encode()
    deadline = time.time() + 30
    dropped = False
    while time.time() < deadline:
        if not d.pending_events():
            time.sleep(0.01)
            continue
        ev = d.next_event()
        if ev.type == X.ClientMessage and ev.client_type == atom("XdndStatus") and not dropped:
            send("XdndDrop", [source.id, 0, X.CurrentTime])
            dropped = True
        elif ev.type == X.SelectionRequest:
            req = ev.requestor
            prop = ev.property or ev.target
            req.change_property(prop, uri_list, 8, data)
            reply = event.SelectionNotify(
                time=ev.time,
                requestor=req,
                selection=ev.selection,
                target=ev.target,
                property=prop,
            )
            req.send_event(reply, event_mask=0)
            d.flush()
        elif ev.type == X.ClientMessage and ev.client_type == atom("XdndFinished"):
            return 0
    print("xdnd_drop: the window did not finish the drop", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
