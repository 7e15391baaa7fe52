"""A fake HBK PMX amplifier for tests: its ASCII command interface on 127.0.0.1."""

from __future__ import annotations

import socket
import threading

from .shared_plant import SharedRigPlant


class FakePmxServer:
    """An HBK PMX's command interface on 127.0.0.1 (ephemeral port): ASCII lines ending in LF
    or CRLF, answers ending in CRLF, "0" accepted, "?" unknown. ``value_query`` answers the
    rig plant's measured tensions as ``"v1,v2"`` (N). Faults: ``silent`` (read but never answer),
    :meth:`drop_connections`."""

    ACCEPTED_PREFIXES = ("pcs", "sps", "sms", "mss", "mrg", "icr", "tar", "SPS", "TAR")

    def __init__(self, plant: SharedRigPlant, value_query: str = "MSV?", port: int = 0):
        self.plant = plant
        self.value_query = value_query
        self.silent = False
        self.queries = 0
        self._server = socket.create_server(("127.0.0.1", port))
        self._server.settimeout(0.1)
        self.port = self._server.getsockname()[1]
        self._clients: list[socket.socket] = []
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._lock = threading.Lock()

    @property
    def url(self) -> str:
        return f"socket://127.0.0.1:{self.port}"

    def start(self) -> FakePmxServer:
        t = threading.Thread(target=self._accept_loop, name="fake-pmx", daemon=True)
        t.start()
        self._threads.append(t)
        return self

    def stop(self) -> None:
        self._stop.set()
        self.drop_connections()
        for t in self._threads:
            t.join(timeout=5.0)
        self._server.close()

    def drop_connections(self) -> None:
        with self._lock:
            clients, self._clients = self._clients, []
        for c in clients:
            try:
                c.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            c.close()

    def _accept_loop(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self._server.accept()
            except (TimeoutError, OSError):
                continue
            conn.settimeout(0.1)
            with self._lock:
                self._clients.append(conn)
            t = threading.Thread(target=self._serve, args=(conn,), daemon=True)
            t.start()
            self._threads.append(t)

    def answer(self, line: str) -> str:
        if line == self.value_query:
            self.queries += 1
            t1, t2 = self.plant.measured_n()
            return f"{t1:.5f},{t2:.5f}"
        if line.startswith(self.ACCEPTED_PREFIXES):
            return "0"
        return "?"

    def _serve(self, conn: socket.socket) -> None:
        buf = b""
        while not self._stop.is_set():
            try:
                chunk = conn.recv(4096)
            except TimeoutError:
                continue
            except OSError:
                return
            if not chunk:
                return
            buf += chunk
            while b"\n" in buf:
                raw, buf = buf.split(b"\n", 1)
                line = raw.rstrip(b"\r").decode("ascii", errors="replace").strip()
                if self.silent:
                    continue
                try:
                    conn.sendall(self.answer(line).encode("ascii") + b"\r\n")
                except OSError:
                    return


__all__ = ["FakePmxServer"]
