"""The meshcat server child process: loopback only, and gone when its block is left."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from elregion.viz.meshcat.server import MeshcatServer

pytestmark = pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs Linux /proc")


def listening_addresses(pid: int) -> list[str]:
    """Local addresses ``ip:port`` of the TCP sockets process ``pid`` listens on."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        target = os.readlink(fd)
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for table, width in (("tcp", 8), ("tcp6", 32)):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A" and fields[9] in inodes:  # 0A: LISTEN
                address, port = fields[1].split(":")
                assert len(address) == width
                found.append(f"{table}:{address}:{int(port, 16)}")
    return found


def test_the_server_listens_on_loopback_only_and_stops_with_its_block() -> None:
    with MeshcatServer() as server:
        server.connect()
        pid = server.pid
        assert pid is not None
        addresses = listening_addresses(pid)
        # Two listeners: zmq and the HTTP file server (meshcat binds the latter to every
        # interface unless told otherwise); both on 127.0.0.1, written little-endian in /proc.
        assert len(addresses) == 2, addresses
        assert all(a.startswith("tcp:0100007F:") for a in addresses), addresses
    assert server.pid is None
    assert not Path(f"/proc/{pid}").exists()


def test_an_error_in_the_block_stops_the_server() -> None:
    with pytest.raises(RuntimeError, match="boom"), MeshcatServer() as server:
        server.connect()
        pid = server.pid
        raise RuntimeError("boom")
    assert pid is not None and server.pid is None
    assert not Path(f"/proc/{pid}").exists()
