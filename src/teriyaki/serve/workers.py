"""`teriyaki serve --workers N`: N server processes on one port, each with a listening socket of its own.

Why not uvicorn's workers: they share one listening socket, and whichever process is idle in `accept`
takes the next connection; when 50 clients connect at once one worker took 44 to 49 of them here (the
other was still busy with its first), so half the cores planned for most of the clients. With
SO_REUSEPORT every worker binds the port itself and the kernel spreads new connections over them by a
hash of the client's address and port. A worker binds only once its models are loaded, so no connection
waits on a worker that is starting; one that dies is replaced (its open streams are lost: their clients
see the stream end without its summary line; no other stream is touched).
"""

from __future__ import annotations

import multiprocessing
import signal
import socket
import sys
import threading

from ..pddl import TeriyakiError


def listening_socket(host: str, port: int) -> socket.socket:
    """A socket bound to host:port that other workers may bind too (SO_REUSEPORT), listening."""
    family, kind, proto, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    sock.bind(address)
    sock.listen(2048)
    return sock


def supervise(workers: int, host: str, port: int, log_level: str) -> None:
    """Start `workers` processes, replace any that ends, stop them all at SIGINT / SIGTERM."""
    if not hasattr(socket, "SO_REUSEPORT"):
        raise TeriyakiError("--workers > 1 needs SO_REUSEPORT (Linux, macOS, BSD)")
    try:
        listening_socket(host, port).close()  # the port is free for us: fail here, in one line, if not
    except OSError as e:
        raise TeriyakiError(f"--host {host} --port {port}: cannot listen ({e.strerror})") from None
    context = multiprocessing.get_context("spawn")  # fresh interpreters: nothing inherited but the environment

    def start() -> multiprocessing.Process:
        p = context.Process(target=_worker, args=(host, port, log_level), daemon=False)
        p.start()
        return p

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    procs = [start() for _ in range(workers)]
    while not stop.wait(0.2):
        for i, p in enumerate(procs):
            if not p.is_alive():
                print(f"teriyaki serve: worker {p.pid} ended (exit {p.exitcode}); starting another",
                      file=sys.stderr, flush=True)
                procs[i] = start()
    for p in procs:
        p.terminate()
    for p in procs:
        p.join(10)
        if p.is_alive():
            p.kill()


def _worker(host: str, port: int, log_level: str) -> None:
    import uvicorn  # noqa: PLC0415

    from .worker_app import app_from_environment  # noqa: PLC0415

    app = app_from_environment()  # models loaded before the port is bound
    server = uvicorn.Server(uvicorn.Config(app, log_level=log_level, timeout_graceful_shutdown=5))
    server.run(sockets=[listening_socket(host, port)])
