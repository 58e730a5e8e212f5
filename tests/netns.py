"""Two network namespaces joined by a cable with a settable fault: two "machines" on one host.

:class:`LinkedNamespaces` makes namespaces ``a`` and ``b`` with private /30 addresses,
loopback up in each and no other route (nothing leaves them), joined through a third,
``m``, where :mod:`link_relay` copies Ethernet frames between two veth pairs (a-m, m-b):
one segment, as over a cable, on which :meth:`LinkedNamespaces.impair` sets a delay or a
loss (``tc netem`` in user space: this VM's kernel has no ``sch_netem``) and
:meth:`LinkedNamespaces.set_link` takes side A's end down.  :meth:`close` removes them all
(also when a set-up step fails).  :func:`why_not` says why they cannot be made here (not
root, no ``ip``, namespaces not permitted), for a clear skip.
"""
from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys
import uuid

#: The /30 of the link: side A .1, side B .2 (the third octet keeps parallel sets apart).
SUBNET_PREFIX = '10.77'


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


def why_not() -> str | None:
    """None when namespaces and veth pairs can be made here, else the reason."""
    if shutil.which('ip') is None:
        return '`ip` (iproute2) is not installed'
    if os.geteuid() != 0:
        return 'network namespaces need root (CAP_NET_ADMIN, CAP_SYS_ADMIN)'
    name = f'hxp-probe-{uuid.uuid4().hex[:6]}'
    r = _ip('netns', 'add', name, check=False)
    if r.returncode != 0:
        return f'`ip netns add` is not permitted here: {r.stderr.strip()}'
    try:
        r = _ip('-n', name, 'link', 'add', 'vp0', 'type', 'veth', 'peer', 'name', 'vp1', check=False)
        if r.returncode != 0:
            return f'veth pairs cannot be made here: {r.stderr.strip()}'
    finally:
        _ip('netns', 'del', name, check=False)
    return None


class LinkedNamespaces:
    """Namespaces ``a`` and ``b`` with ``dev_a``/``dev_b`` at ``addr_a``/``addr_b``, joined
    through the relay in namespace ``m``."""

    def __init__(self) -> None:
        tag = uuid.uuid4().hex[:6]
        self.a, self.b, self.m = f'hxp-{tag}-a', f'hxp-{tag}-b', f'hxp-{tag}-m'
        self.dev_a, self.dev_b = f'hxp{tag}a', f'hxp{tag}b'
        relay_a, relay_b = f'hxp{tag}ma', f'hxp{tag}mb'
        octet = int(tag, 16) % 250 + 1
        self.addr_a, self.addr_b = f'{SUBNET_PREFIX}.{octet}.1', f'{SUBNET_PREFIX}.{octet}.2'
        self._made: list[str] = []
        self.relay: subprocess.Popen | None = None
        try:
            for ns in (self.a, self.b, self.m):
                _ip('netns', 'add', ns)
                self._made.append(ns)
                _ip('-n', ns, 'link', 'set', 'lo', 'up')
            for ns, dev, peer in ((self.a, self.dev_a, relay_a), (self.b, self.dev_b, relay_b)):
                _ip('-n', ns, 'link', 'add', dev, 'type', 'veth', 'peer', 'name', peer, 'netns', self.m)
                _ip('-n', self.m, 'link', 'set', peer, 'promisc', 'on', 'up')
            for ns, dev, addr in ((self.a, self.dev_a, self.addr_a), (self.b, self.dev_b, self.addr_b)):
                _ip('-n', ns, 'addr', 'add', f'{addr}/30', 'dev', dev)
                _ip('-n', ns, 'link', 'set', dev, 'up')
            self.relay = subprocess.Popen(
                self.exec_prefix(self.m) + [sys.executable, str(pathlib.Path(__file__).with_name('link_relay.py')),
                                            relay_a, relay_b],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
            self._answer('ready')
        except (subprocess.CalledProcessError, RuntimeError) as exc:
            self.close()
            what = f'{" ".join(exc.cmd)}: {exc.stderr.strip()}' if isinstance(exc, subprocess.CalledProcessError) else exc
            raise RuntimeError(f'network namespace set-up failed: {what}') from None

    def _answer(self, what: str) -> str:
        line = self.relay.stdout.readline().strip()
        if not line.startswith('ok'):
            raise RuntimeError(f'the link relay did not answer {what}: {line!r} (exit {self.relay.poll()})')
        return line

    def exec_prefix(self, ns: str) -> list[str]:
        """The command prefix that runs a program in namespace ``ns``."""
        return ['ip', 'netns', 'exec', ns]

    def routes(self, ns: str) -> str:
        """``ip route`` of ``ns`` (the test checks there is no default route)."""
        return _ip('-n', ns, 'route', 'show').stdout

    def set_link(self, up: bool) -> None:
        """Side A's end of the cable up or down (the relay's end loses its carrier)."""
        _ip('-n', self.a, 'link', 'set', self.dev_a, 'up' if up else 'down')

    def impair(self, delay_s: float = 0.0, loss: float = 0.0) -> str:
        """Every frame, both ways, held ``delay_s`` and dropped with probability ``loss``
        (0, 0: a clean cable); returns the relay's confirmation once it holds."""
        self.relay.stdin.write(f'delay {delay_s}\nloss {loss}\n')
        self.relay.stdin.flush()
        self._answer('delay')
        return self._answer('loss')

    def close(self) -> None:
        """Stop the relay and remove the namespaces (the veth pairs go with them); safe to
        call twice."""
        if self.relay is not None and self.relay.poll() is None:
            self.relay.stdin.close()
            try:
                self.relay.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.relay.kill()
        while self._made:
            _ip('netns', 'del', self._made.pop(), check=False)
