"""Two network namespaces joined by a veth pair: two "machines" on one host for the tests.

:class:`LinkedNamespaces` makes two namespaces with unique names, a veth pair between
them with private /30 addresses, loopback up in each and no other route (nothing leaves
the pair), and removes them all again (:meth:`close`; also when a set-up step fails).
:func:`why_not` says why they cannot be made here (not root, no ``ip``/``tc``, namespaces
not permitted), for a clear skip.  Faults on the link are applied from outside:
:meth:`LinkedNamespaces.set_link` (link down / up) and :meth:`netem` (``tc netem``).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import uuid

#: The /30 of the link: side A .1, side B .2 (the third octet keeps parallel sets apart).
SUBNET_PREFIX = '10.77'


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


def why_not() -> str | None:
    """None when namespaces and veth pairs can be made here, else the reason."""
    for tool in ('ip', 'tc'):
        if shutil.which(tool) is None:
            return f'`{tool}` (iproute2) is not installed'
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
    """Namespaces ``a`` and ``b`` with veth ``dev_a``/``dev_b`` at ``addr_a``/``addr_b``."""

    def __init__(self) -> None:
        tag = uuid.uuid4().hex[:6]
        self.a, self.b = f'hxp-{tag}-a', f'hxp-{tag}-b'
        self.dev_a, self.dev_b = f'hxp{tag}a', f'hxp{tag}b'
        octet = int(tag, 16) % 250 + 1
        self.addr_a, self.addr_b = f'{SUBNET_PREFIX}.{octet}.1', f'{SUBNET_PREFIX}.{octet}.2'
        self._made: list[str] = []
        try:
            for ns in (self.a, self.b):
                _ip('netns', 'add', ns)
                self._made.append(ns)
                _ip('-n', ns, 'link', 'set', 'lo', 'up')
            _ip('-n', self.a, 'link', 'add', self.dev_a, 'type', 'veth', 'peer', 'name', self.dev_b,
                'netns', self.b)
            for ns, dev, addr in ((self.a, self.dev_a, self.addr_a), (self.b, self.dev_b, self.addr_b)):
                _ip('-n', ns, 'addr', 'add', f'{addr}/30', 'dev', dev)
                _ip('-n', ns, 'link', 'set', dev, 'up')
        except subprocess.CalledProcessError as exc:
            self.close()
            raise RuntimeError(f'network namespace set-up failed: {" ".join(exc.cmd)}: {exc.stderr.strip()}') from None

    def exec_prefix(self, ns: str) -> list[str]:
        """The command prefix that runs a program in namespace ``ns``."""
        return ['ip', 'netns', 'exec', ns]

    def routes(self, ns: str) -> str:
        """``ip route`` of ``ns`` (the test checks there is no default route)."""
        return _ip('-n', ns, 'route', 'show').stdout

    def set_link(self, up: bool) -> None:
        """Side A's end of the veth up or down (the carrier of both ends follows)."""
        _ip('-n', self.a, 'link', 'set', self.dev_a, 'up' if up else 'down')

    def netem(self, spec: list[str] | None) -> None:
        """``tc qdisc replace ... netem SPEC`` on both ends (None: remove it); both ends, so
        each direction of the link sees the fault once."""
        for ns, dev in ((self.a, self.dev_a), (self.b, self.dev_b)):
            if spec is None:
                subprocess.run(['ip', 'netns', 'exec', ns, 'tc', 'qdisc', 'del', 'dev', dev, 'root'],
                               capture_output=True, text=True)
            else:
                subprocess.run(['ip', 'netns', 'exec', ns, 'tc', 'qdisc', 'replace', 'dev', dev, 'root',
                                'netem', *spec], capture_output=True, text=True, check=True)

    def netem_missing(self) -> str | None:
        """None when ``tc netem`` works on the link, else why not (a kernel without sch_netem)."""
        r = subprocess.run(['ip', 'netns', 'exec', self.a, 'tc', 'qdisc', 'replace', 'dev', self.dev_a, 'root',
                            'netem', 'delay', '1ms'], capture_output=True, text=True)
        if r.returncode != 0:
            return f'tc netem is not available here ({r.stderr.strip() or "exit " + str(r.returncode)})'
        self.netem(None)
        return None

    def close(self) -> None:
        """Remove the namespaces (the veth pair goes with them); safe to call twice."""
        while self._made:
            _ip('netns', 'del', self._made.pop(), check=False)
