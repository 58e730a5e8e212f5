"""An Ethernet relay between two interfaces with a settable delay and loss: netem in user space.

``python link_relay.py DEV1 DEV2`` (run inside the namespace that holds both ends) copies
every frame that arrives on one interface out of the other, through AF_PACKET sockets, so
the two namespaces on either side share one Ethernet segment as over a cable.  The fault
is set by lines on standard input, each answered ``ok ...`` on standard output once it
holds:

* ``delay SECONDS``: each frame leaves SECONDS after it arrived (order kept);
* ``loss FRACTION``: each frame is dropped with that probability (``random``, seeded);
* ``clear``: neither.

It stands in for ``tc qdisc ... netem delay 5ms`` / ``loss 5%`` on kernels without
``sch_netem``.  UDP checksums of IPv4 frames are set to 0 ("not computed", RFC 768):
frames sent by a local socket on a veth carry a checksum left for the hardware to fill
(checksum offload), which the receiving stack would otherwise refuse.  Counts go to
standard error at the end (EOF on standard input or SIGTERM), with how late a held frame
left at the most (``late_max_ms``, past its due time).

The relay is the cable, not a host: where permitted it runs under SCHED_FIFO at
``RELAY_PRIORITY``, above every node of the graph (the graph's highest is 50), so the
nodes' load on either side does not queue frames behind a starved relay (a normal-policy
relay beside two FIFO graphs held frames tens of ms: 5 ms of delay became 30-52 ms).
"""
from __future__ import annotations

import collections
import os
import random
import select
import signal
import socket
import sys
import time

RELAY_PRIORITY = 60
ETH_P_ALL = 0x0003
PACKET_OUTGOING = 4
ETH_HEADER = 14


def zero_udp_checksum(frame: bytearray) -> None:
    """Set the UDP checksum of an IPv4 frame (the first fragment) to 0, in place."""
    if len(frame) < ETH_HEADER + 20 or frame[12:14] != b'\x08\x00':
        return
    ihl = (frame[ETH_HEADER] & 0x0F) * 4
    proto = frame[ETH_HEADER + 9]
    frag_offset = ((frame[ETH_HEADER + 6] & 0x1F) << 8) | frame[ETH_HEADER + 7]
    at = ETH_HEADER + ihl + 6
    if proto == 17 and frag_offset == 0 and len(frame) >= at + 2:
        frame[at:at + 2] = b'\x00\x00'


class Relay:
    """Frames between two AF_PACKET sockets, each held ``delay_s`` and dropped with ``loss``."""

    def __init__(self, dev1: str, dev2: str, seed: int = 1) -> None:
        self.socks = []
        for dev in (dev1, dev2):
            s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
            s.bind((dev, 0))
            s.setblocking(False)
            self.socks.append(s)
        self.other = {self.socks[0].fileno(): self.socks[1], self.socks[1].fileno(): self.socks[0]}
        self.delay_s, self.loss = 0.0, 0.0
        self.rng = random.Random(seed)
        self.queue: collections.deque = collections.deque()   # (due, out socket, frame); due in order
        self.counts = collections.Counter()
        self.late_max_s = 0.0

    def set(self, line: str) -> str:
        word, *rest = line.split()
        if word == 'delay':
            self.delay_s = float(rest[0])
        elif word == 'loss':
            self.loss = float(rest[0])
        elif word == 'clear':
            self.delay_s, self.loss = 0.0, 0.0
        else:
            return f'error unknown command {line!r}'
        return f'ok delay {self.delay_s} loss {self.loss}'

    def _receive(self, sock: socket.socket, now: float) -> None:
        out = self.other[sock.fileno()]
        for _ in range(64):
            try:
                data, addr = sock.recvfrom(65536)
            except BlockingIOError:
                return
            if addr[2] == PACKET_OUTGOING:      # our own copy out of this interface
                continue
            self.counts['received'] += 1
            if self.loss and self.rng.random() < self.loss:
                self.counts['dropped'] += 1
                continue
            frame = bytearray(data)
            zero_udp_checksum(frame)
            if self.delay_s:
                self.queue.append((now + self.delay_s, out, frame))
            else:
                self._send(out, frame)

    def _send(self, out: socket.socket, frame: bytearray) -> None:
        try:
            out.send(frame)
            self.counts['sent'] += 1
        except OSError:                 # the other end is down: the frame is lost, as on a cable
            self.counts['send_failed'] += 1

    def run(self, control) -> None:
        fds = [s.fileno() for s in self.socks] + [control.fileno()]
        by_fd = {s.fileno(): s for s in self.socks}
        pending = b''
        while True:
            now = time.monotonic()
            while self.queue and self.queue[0][0] <= now:
                due, out, frame = self.queue.popleft()
                self.late_max_s = max(self.late_max_s, now - due)
                self._send(out, frame)
            timeout = max(0.0, self.queue[0][0] - now) if self.queue else None
            ready, _, _ = select.select(fds, [], [], timeout)
            now = time.monotonic()
            for fd in ready:
                if fd == control.fileno():
                    data = os.read(fd, 4096)    # not readline: a buffered second line would wait
                    if not data:
                        return
                    pending += data
                    *lines, pending = pending.split(b'\n')
                    for line in lines:
                        if line.strip():
                            print(self.set(line.decode()), flush=True)
                else:
                    self._receive(by_fd[fd], now)


def main() -> int:
    dev1, dev2 = sys.argv[1:3]
    relay = Relay(dev1, dev2)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(RELAY_PRIORITY))
        policy = f'SCHED_FIFO {RELAY_PRIORITY}'
    except PermissionError:
        policy = 'normal policy (SCHED_FIFO not permitted)'
    print(f'ok ready ({policy})', flush=True)
    try:
        relay.run(sys.stdin)
    finally:
        print(f'[link_relay] {dict(relay.counts)}, late_max_ms {1e3 * relay.late_max_s:.2f}, {policy}',
              file=sys.stderr, flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
