"""ZeroMQ transport between the coupling master (ROUTER, binds) and the solvers (DEALER, connect).

Every receive polls with a timeout. While a solver works on a command it sends heartbeats, and while the
master waits on one solver it sends heartbeats to the others, so that a long DEM window is never taken for a
hang and a solver that lost its master notices. The master also watches the exit status of the processes it
started, so a killed solver is reported within a poll interval.

Optional CURVE (`--curve-keys DIR`, keys made by `cosim keys DIR`): the master is a CURVE server with
DIR/master.key_secret and lets in only clients whose public key is in DIR/authorized/; a solver uses
DIR/solver.key_secret and the master's DIR/master.key. Traffic is then encrypted, and a process without an
authorized key cannot join the run (its handshake is refused before any message is read).
"""
from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import zmq

from .protocol import Message, ProtocolError, decode, encode

POLL_S = 0.1
HEARTBEAT_S = 0.5
# Zero-copy sends hand the buffer's release to pyzmq's garbage-collector thread, which costs more than
# copying up to about a megabyte (measured: 240 kB round trip 500 us zero-copy, 280 us copied).
ZERO_COPY_ABOVE = 1 << 20
# A peer the socket can no longer reach is most often a process that just died; its exit status, once the OS
# has it, names the cause better than the socket error does.
UNREACHABLE_GRACE_S = 1.0
MASTER_KEY = "master"
SOLVER_KEY = "solver"
AUTHORIZED = "authorized"


def make_keys(directory: Path) -> list[Path]:
    """A master and a solver key pair in `directory`, the solver's public key authorized; returns the files."""
    import zmq.auth
    directory.mkdir(parents=True, exist_ok=True)
    for name in (MASTER_KEY, SOLVER_KEY):
        for suffix in (".key", ".key_secret"):
            if (directory / (name + suffix)).exists():
                raise EndpointError(f"{directory / (name + suffix)} exists: keys are never overwritten")
    files = []
    for name in (MASTER_KEY, SOLVER_KEY):
        public, secret = zmq.auth.create_certificates(str(directory), name)
        os.chmod(secret, 0o600)
        files += [Path(public), Path(secret)]
    (directory / AUTHORIZED).mkdir(exist_ok=True)
    authorized = directory / AUTHORIZED / (SOLVER_KEY + ".key")
    authorized.write_bytes((directory / (SOLVER_KEY + ".key")).read_bytes())
    return files + [authorized]


def _load_key(path: Path, secret: bool) -> tuple[bytes, bytes | None]:
    import zmq.auth
    if not path.is_file():
        raise EndpointError(f"CURVE key file {str(path)!r} does not exist (make keys with `cosim keys DIR`)")
    try:
        public, private = zmq.auth.load_certificate(str(path))
    except (ValueError, OSError) as exc:
        raise EndpointError(f"CURVE key file {str(path)!r} is not a key: {exc}") from None
    if secret and private is None:
        raise EndpointError(f"CURVE key file {str(path)!r} has no secret key")
    return public, private


class SolverFault(RuntimeError):
    """A solver died, hung, broke the protocol or reported an error; the message names it."""

    def __init__(self, role: str, message: str):
        super().__init__(f"{role} solver: {message}")
        self.role = role
        self.detail = message


@dataclass
class Peer:
    role: str
    identity: bytes
    pid: int
    process: object = None  # subprocess.Popen when the master started it
    last_seen: float = field(default_factory=time.monotonic)
    last_sent: float = field(default_factory=time.monotonic)


class MasterTransport:
    def __init__(self, bind: str = "tcp://127.0.0.1:0", hang_timeout: float = 6.0, curve_keys: Path | None = None):
        if curve_keys is not None:
            public, secret = _load_key(Path(curve_keys) / (MASTER_KEY + ".key_secret"), secret=True)
            authorized = Path(curve_keys) / AUTHORIZED
            if not authorized.is_dir() or not any(authorized.glob("*.key")):
                raise EndpointError(f"no authorized solver keys in {str(authorized)!r} (make keys with "
                                    f"`cosim keys DIR`)")
        self.ctx = zmq.Context()
        self.auth = None
        self.sock = self.ctx.socket(zmq.ROUTER)
        self.sock.copy_threshold = ZERO_COPY_ABOVE
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.setsockopt(zmq.ROUTER_MANDATORY, 1)
        if curve_keys is not None:
            from zmq.auth.thread import ThreadAuthenticator
            self.auth = ThreadAuthenticator(self.ctx)
            self.auth.start()
            self.auth.configure_curve(domain="*", location=str(authorized))
            self.sock.curve_secretkey = secret
            self.sock.curve_publickey = public
            self.sock.curve_server = True
        # zmq spells "any free port" as '*'; users and our defaults say 0 like everyone else.
        try:
            self.sock.bind(bind[:-2] + ":*" if bind.endswith(":0") else bind)
        except zmq.ZMQError as exc:
            self.close()
            raise EndpointError(f"cannot bind {bind}: {exc}") from None
        self.endpoint = self.sock.getsockopt_string(zmq.LAST_ENDPOINT)
        self.hang_timeout = hang_timeout
        self.peers: dict[str, Peer] = {}
        self.processes: dict[str, object] = {}
        self._seq = 0
        # requests sent and not yet answered, and replies that came while the master waited on another one
        self._outstanding: set[tuple[str, int]] = set()
        self._early: dict[tuple[str, int], Message] = {}
        self._poller = zmq.Poller()
        self._poller.register(self.sock, zmq.POLLIN)

    # ---------------------------------------------------------------- processes and handshake
    def watch_process(self, role: str, process) -> None:
        self.processes[role] = process

    def _check_processes(self) -> None:
        for role, proc in self.processes.items():
            code = proc.poll()
            if code is not None:
                how = f"was killed by signal {-code}" if code < 0 else f"exited with status {code}"
                raise SolverFault(role, f"process {proc.pid} {how}")

    def accept(self, roles: list[str], timeout: float) -> None:
        """Waits until every role has said hello with our protocol version."""
        deadline = time.monotonic() + timeout
        while any(r not in self.peers for r in roles):
            self._check_processes()
            if time.monotonic() > deadline:
                missing = [r for r in roles if r not in self.peers]
                raise SolverFault(missing[0], f"did not connect within {timeout:g} s")
            frames = self._recv_frames()
            if frames is None:
                continue
            identity, body = frames[0].bytes, frames[1:]
            try:
                msg = decode(body)
            except ProtocolError as exc:
                self._send_raw(identity, Message("error", {"message": f"handshake rejected: {exc}"}))
                raise SolverFault("unknown", f"handshake rejected: {exc}") from None
            role = msg.fields.get("role")
            if msg.type != "hello" or role not in roles or role in self.peers:
                self._send_raw(identity, Message("error", {"message": f"unexpected {msg.type} from {role!r}"}))
                continue
            self.peers[role] = Peer(role, identity, int(msg.fields.get("pid", -1)), self.processes.get(role))
            self._send_raw(identity, Message("welcome", {"role": role}, seq=msg.seq))

    # ---------------------------------------------------------------- requests
    def send(self, role: str, mtype: str, fields: dict | None = None, arrays: dict | None = None) -> int:
        self._seq += 1
        self._send_raw(self.peers[role].identity, Message(mtype, fields or {}, arrays or {}, self._seq))
        self.peers[role].last_sent = time.monotonic()
        self._outstanding.add((role, self._seq))
        return self._seq

    def wait(self, role: str, seq: int, timeout: float | None = None, patience: float | None = None) -> Message:
        """The reply to request `seq`; heartbeats keep it alive, silence past the hang timeout (or `patience`,
        for a command whose library calls may hold the GIL and so silence the heartbeat thread) is a fault.
        Replies to other requests still outstanding (two solvers working at once) are kept for their own wait."""
        if (role, seq) in self._early:
            self._outstanding.discard((role, seq))
            return self._early.pop((role, seq))
        peer = self.peers[role]
        peer.last_seen = time.monotonic()
        started = time.monotonic()
        silence = self.hang_timeout if patience is None else max(patience, self.hang_timeout)
        while True:
            self._check_processes()
            now = time.monotonic()
            if now - peer.last_seen > silence:
                raise SolverFault(role, f"stopped answering (no reply or heartbeat for {silence:g} s)")
            if timeout is not None and now - started > timeout:
                raise SolverFault(role, f"no reply within {timeout:g} s")
            self._heartbeat_idle(exclude=role)
            frames = self._recv_frames()
            if frames is None:
                continue
            sender = self._peer_of(frames[0].bytes)
            if sender is None:
                continue
            sender.last_seen = time.monotonic()
            try:
                msg = decode(frames[1:])
            except ProtocolError as exc:
                raise SolverFault(sender.role, f"sent a malformed message: {exc}") from None
            if msg.type == "heartbeat":
                continue
            if msg.type == "error":
                raise SolverFault(sender.role, msg.fields.get("message", "unspecified error"))
            if sender is peer and msg.seq == seq:
                self._outstanding.discard((role, seq))
                return msg
            if (sender.role, msg.seq) in self._outstanding:
                self._early[(sender.role, msg.seq)] = msg
                continue
            raise SolverFault(sender.role, f"unexpected {msg.type!r} (seq {msg.seq}) while waiting for {role}")

    def request(self, role: str, mtype: str, fields: dict | None = None, arrays: dict | None = None,
                timeout: float | None = None, patience: float | None = None) -> Message:
        return self.wait(role, self.send(role, mtype, fields, arrays), timeout, patience)

    # ---------------------------------------------------------------- internals
    def _peer_of(self, identity: bytes) -> Peer | None:
        return next((p for p in self.peers.values() if p.identity == identity), None)

    def _heartbeat_idle(self, exclude: str) -> None:
        now = time.monotonic()
        for peer in self.peers.values():
            if peer.role != exclude and now - peer.last_sent > HEARTBEAT_S:
                self._send_raw(peer.identity, Message("heartbeat"))
                peer.last_sent = now

    def _recv_frames(self) -> list | None:
        if not self._poller.poll(POLL_S * 1000):
            return None
        return self.sock.recv_multipart(copy=False)

    def _send_raw(self, identity: bytes, msg: Message) -> None:
        try:
            self.sock.send_multipart([identity] + encode(msg), copy=False)
        except zmq.ZMQError as exc:
            peer = self._peer_of(identity)
            role = peer.role if peer else "unknown"
            self._report_exit(role)
            raise SolverFault(role, f"cannot be reached: {exc}") from None

    def _report_exit(self, role: str) -> None:
        process = self.processes.get(role)
        if process is None:
            return
        try:
            process.wait(timeout=UNREACHABLE_GRACE_S)
        except subprocess.TimeoutExpired:
            return
        self._check_processes()

    def close(self) -> None:
        if self.auth is not None:
            self.auth.stop()
        self.sock.close(linger=0)
        self.ctx.term()


class EndpointError(ValueError):
    """The endpoint the master was told to bind is unusable (in use, malformed)."""


class CommandError(Exception):
    """A solver-side error the user can act on; its message is reported as it is."""


class WorkThread:
    """The one thread that runs every command of a solver process, for the whole process.

    A threading layer keeps per-thread state for the thread that launches parallel work: TBB builds a task arena
    for each new calling thread (measured: 5 spheres, 9,800 steps, 124 s on a new thread per window against
    2.3 s on one thread), and numba's thread count (`numba.set_num_threads`) belongs to the thread that set it.
    So the set-up (thread count, warm-up) and every command run here, and the listening thread only keeps the
    heartbeat going.
    """

    def __init__(self, name: str):
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while True:
            job, done = self._jobs.get()
            job()
            done.set()

    def submit(self, job: Callable[[], None]) -> threading.Event:
        """Queues `job`; the event is set once it has run (`job` handles its own errors)."""
        done = threading.Event()
        self._jobs.put((job, done))
        return done

    def call(self, function: Callable, *args):
        """Runs `function(*args)` here and returns its result, or raises what it raised."""
        outcome: dict = {}

        def job():
            try:
                outcome["value"] = function(*args)
            except BaseException as exc:  # noqa: BLE001 - re-raised on the caller's thread
                outcome["error"] = exc

        self.submit(job).wait()
        if "error" in outcome:
            raise outcome["error"]
        return outcome["value"]


class SolverEndpoint:
    """The solver side: connects, says hello, and serves commands until shutdown or until the master is gone."""

    def __init__(self, endpoint: str, role: str, idle_timeout: float = 30.0, curve_keys: Path | None = None):
        self.role = role
        self.idle_timeout = idle_timeout
        if curve_keys is not None:
            public, secret = _load_key(Path(curve_keys) / (SOLVER_KEY + ".key_secret"), secret=True)
            server, _ = _load_key(Path(curve_keys) / (MASTER_KEY + ".key"), secret=False)
        self.ctx = zmq.Context()
        self.sock = self.ctx.socket(zmq.DEALER)
        self.sock.copy_threshold = ZERO_COPY_ABOVE
        self.sock.setsockopt(zmq.LINGER, 0)
        # Whatever the mechanism, a refused handshake is reported instead of waiting out the timeout.
        self.monitor = self.sock.get_monitor_socket(zmq.EVENT_HANDSHAKE_FAILED_AUTH
                                                    | zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL
                                                    | zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL)
        if curve_keys is not None:
            self.sock.curve_secretkey = secret
            self.sock.curve_publickey = public
            self.sock.curve_serverkey = server
        self.sock.connect(endpoint)
        self._parent = os.getppid()
        self.worker = WorkThread(f"{role}-work")

    def _recv(self, timeout: float) -> Message | None:
        if not self.sock.poll(timeout * 1000):
            return None
        return decode(self.sock.recv_multipart(copy=False))

    def _send(self, msg: Message) -> None:
        self.sock.send_multipart(encode(msg), copy=False)

    def _master_gone(self, silent_for: float) -> bool:
        return silent_for > self.idle_timeout or os.getppid() != self._parent

    def serve(self, handlers: dict[str, Callable[[Message], Message]]) -> int:
        """Serves until `shutdown`; returns the process exit code."""
        try:
            reply, refused = self._hello()
            if refused:
                return self._fail(f"the master refused the connection ({refused}): check --curve-keys")
            if reply is None:
                return self._fail(f"no answer from the master within {self.idle_timeout:g} s")
            if reply.type != "welcome":
                return self._fail(f"master refused us: {reply.fields.get('message', reply.type)}")
            last_heard = time.monotonic()
            while True:
                try:
                    msg = self._recv(POLL_S * 5)
                except ProtocolError as exc:
                    return self._fail(f"malformed message from the master: {exc}")
                if msg is None:
                    if self._master_gone(time.monotonic() - last_heard):
                        return self._fail("lost the master (no message within the timeout); exiting")
                    continue
                last_heard = time.monotonic()
                if msg.type == "heartbeat":
                    continue
                if msg.type == "shutdown":
                    self._send(Message("ok", seq=msg.seq))
                    return 0
                handler = handlers.get(msg.type)
                if handler is None:
                    self._send(Message("error", {"message": f"unknown command {msg.type!r}"}, seq=msg.seq))
                    continue
                reply = self._run_with_heartbeats(handler, msg)
                reply.seq = msg.seq
                try:
                    self._send(reply)
                except ProtocolError as exc:
                    self._send(Message("error", {"message": f"cannot send the reply: {exc}"}, seq=msg.seq))
                last_heard = time.monotonic()
        finally:
            self.sock.disable_monitor()
            self.monitor.close(linger=0)
            self.sock.close(linger=0)
            self.ctx.term()

    def _hello(self) -> tuple[Message | None, str]:
        """Says hello and waits for the answer, both within the timeout: a DEALER's send blocks until a
        handshake has completed, which a refused one never does."""
        from zmq.utils.monitor import recv_monitor_message
        poller = zmq.Poller()
        poller.register(self.sock, zmq.POLLOUT)
        poller.register(self.monitor, zmq.POLLIN)
        deadline = time.monotonic() + self.idle_timeout
        sent = False
        while time.monotonic() < deadline:
            ready = dict(poller.poll(POLL_S * 1000))
            if self.sock in ready and not sent:
                # A refused handshake drops the connection's pipe between the poll and the send, and a DEALER
                # with no pipe blocks in send: never block here.
                try:
                    self.sock.send_multipart(encode(Message("hello", {"role": self.role, "pid": os.getpid()})),
                                             flags=zmq.NOBLOCK, copy=False)
                except zmq.Again:
                    time.sleep(POLL_S)
                    continue
                sent = True
                poller.modify(self.sock, zmq.POLLIN)
            elif self.sock in ready:
                return decode(self.sock.recv_multipart(copy=False)), ""
            if self.monitor in ready:
                event = recv_monitor_message(self.monitor)
                if event["event"] == zmq.EVENT_HANDSHAKE_FAILED_AUTH:
                    return None, "authentication failed: our key is not authorized"
                return None, "handshake failed: CURVE on one side only, or another master's key"
        return None, ""

    def _run_with_heartbeats(self, handler, msg: Message) -> Message:
        result: dict = {}

        def work():
            try:
                result["reply"] = handler(msg)
            except CommandError as exc:
                result["reply"] = Message("error", {"message": str(exc)})
            except Exception as exc:  # noqa: BLE001 - any failure must reach the master as an error reply
                traceback.print_exc(file=sys.stderr)
                result["reply"] = Message("error", {"message": f"internal error in {msg.type}: {exc!r}"})

        done = self.worker.submit(work)
        while not done.wait(HEARTBEAT_S):
            self._send(Message("heartbeat"))
            if os.getppid() != self._parent:
                os._exit(3)
        return result["reply"]

    def _fail(self, text: str) -> int:
        print(f"{self.role}-solver: {text}", file=sys.stderr)
        return 3


def die_with_parent(parent: int) -> bool:
    """Asks Linux to end this process when the process `parent` that started it dies (no orphans even on
    SIGKILL). False: the parent died already, before the request could be made (while this process imported)."""
    if sys.platform.startswith("linux"):
        import ctypes
        import signal
        try:
            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except OSError:
            pass
    return os.getppid() == parent
