"""Shared by the FlightGear tests: UDP listeners on consecutive loopback ports, standing in for FlightGear."""

from __future__ import annotations

import random
import socket

import pytest


class Listeners:
    """n UDP sockets bound on 127.0.0.1 at consecutive ports base .. base + n - 1."""

    def __init__(self, n: int) -> None:
        rng = random.Random()
        for _ in range(200):
            base = rng.randrange(20000, 60000)
            socks: list[socket.socket] = []
            try:
                for i in range(n):
                    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                    socks.append(s)
                    s.bind(("127.0.0.1", base + i))
            except OSError:
                for s in socks:
                    s.close()
                continue
            self.base, self.socks = base, socks
            for s in socks:
                s.settimeout(0.05)
            return
        raise RuntimeError("no free consecutive UDP ports")

    def receive(self, i: int, limit: int = 1000) -> list[bytes]:
        """Every datagram waiting on socket i (up to limit)."""
        out = []
        s = self.socks[i]
        s.setblocking(False)
        try:
            while len(out) < limit:
                out.append(s.recv(65536))
        except BlockingIOError:
            pass
        finally:
            s.settimeout(0.05)
        return out

    def close(self) -> None:
        for s in self.socks:
            s.close()


@pytest.fixture
def listeners():
    made: list[Listeners] = []

    def make(n: int) -> Listeners:
        made.append(Listeners(n))
        return made[-1]

    yield make
    for lst in made:
        lst.close()
