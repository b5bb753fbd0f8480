"""The FCC's control loop does no file I/O: the GCS endpoint hands the parameter file and the signing timestamps
to a writer thread (fcc/gcs_link/persist.py)."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

import gcs  # noqa: F401 - the MAVLink policy first
from fcc.core import FlightComputer
from fcc.fcc_params import make_registry
from fcc.gcs_link import persist
from fcc.gcs_link.persist import BackgroundWriter
from fcc.gcs_link.server import GcsServer
from fcc.gcs_link.signing import LinkSigning


@pytest.fixture
def writers(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, Path]]:
    """Every file write the writer makes, with the thread that made it (the real write still happens)."""
    seen: list[tuple[str, Path]] = []
    real = persist.write_atomically

    def recording(path: Path, text: str) -> None:
        seen.append((threading.current_thread().name, path))
        real(path, text)

    monkeypatch.setattr(persist, "write_atomically", recording)
    return seen


def test_the_latest_text_of_a_path_is_written_once_the_queue_drains(tmp_path: Path) -> None:
    w = BackgroundWriter()
    target = tmp_path / "p.parm"
    for i in range(200):
        w.submit(target, f"value {i}\n")
    assert w.flush(5.0)
    assert target.read_text() == "value 199\n" and 1 <= w.writes <= 200 and w.errors == 0
    assert not (tmp_path / "p.parm.tmp").exists()
    w.submit(tmp_path / "missing-dir" / "x", "text")  # a directory that does not exist: counted, no crash
    assert w.flush(5.0) and w.errors == 1 and "missing-dir" in (w.last_error or "")
    w.close()


def test_param_set_and_signing_timestamps_are_written_by_the_writer_thread(tmp_path: Path, writers) -> None:
    key = tmp_path / "key"
    key.write_text("correct horse battery staple\n")
    params = tmp_path / "fcc.parm"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs_sock:
        gcs_sock.bind(("127.0.0.1", 0))
        server = GcsServer(FlightComputer(), [f"udpout:127.0.0.1:{gcs_sock.getsockname()[1]}"], params_path=params,
                           signing=LinkSigning.from_key_file(key))  # fmt: skip
        try:
            server.links[0].write(b"")  # udpout: bind its socket, so it has an address to send to
            to = server.links[0].port.getsockname()
            signer = mavlink.MAVLink(None, 255, 190)
            assert server.signing is not None
            signer.signing.secret_key = server.signing.key
            signer.signing.sign_outgoing = True
            signer.signing.link_id = 3
            signer.signing.timestamp = server.links[0].mav.signing.timestamp
            msg = mavlink.MAVLink_param_set_message(1, 1, b"OA_MARGIN_M", 1.75, mavlink.MAV_PARAM_TYPE_REAL32)
            gcs_sock.sendto(msg.pack(signer), to)
            deadline = time.monotonic() + 5
            while server.counters.received == 0 and time.monotonic() < deadline:
                server.poll()
                time.sleep(0.005)
            assert server.fc.params.get("OA_MARGIN_M") == pytest.approx(1.75)
            server.tick(time.monotonic())  # the signing timestamps are due (first tick)
            assert server.writer.flush(5.0)
            reloaded = make_registry()
            assert reloaded.load(params) == [] and reloaded.get("OA_MARGIN_M") == pytest.approx(1.75)
            assert key.with_name("key.timestamps").exists()
            assert {p.name for _, p in writers} == {"fcc.parm", "key.timestamps"}
            assert {t for t, _ in writers} == {"fcc file writer"}, "never the control loop's thread"
        finally:
            server.close()
