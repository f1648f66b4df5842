"""Jupyter kernels forked from one warm process, so that a page's kernel starts with its heavy libraries
already imported.

Importing torch, numpy, gymnasium and ipykernel costs a fresh interpreter about 2.5 s of CPU on the 2-core
machine, and the notebook phase of `make test` starts over a hundred kernels (every page, once per language).
So each pytest process that runs notebooks starts one server that imports them once, and each kernel is a fork
of it (nbval_cache.py puts the client below in the kernelspec nbval launches).

    python forked_kernel.py serve SOCKET          the warm server: imports PRELOADED, then forks one kernel per
                                                  request, and stops when the process that started it is gone
    python forked_kernel.py kernel -f CONN_FILE   what Jupyter starts as "the kernel": asks the server for one
                                                  and stands in for it until it exits

A forked kernel starts as `python -m ipykernel_launcher -f CONN_FILE` started by Jupyter would: in the client's
working folder, with the client's environment and standard streams (passed over the socket), nothing of the
server's on ``sys.path``, a process group of its own and fresh random state (numpy's global generator is
reseeded; Python's ``random`` reseeds itself after a fork). The client forwards SIGINT (Jupyter's interrupt),
SIGTERM, SIGHUP and SIGQUIT to the kernel and exits with its exit status. A kernel whose client is gone (a
kernel manager's SIGKILL) kills its own process group; a client whose parent is gone kills its kernel (in a
fresh kernel, ipykernel's parent poller does that: in a fork it watches the server, which read
``JPY_PARENT_PID`` before any kernel existed).

Where a forked kernel could differ from a fresh one, the client starts a fresh one instead (it becomes
``ipykernel_launcher``): no server (``SPINUP_LITE_KERNEL_SERVER`` unset, or not up yet), or a variable that acts
when the preloaded libraries are imported (``IMPORT_TIME_ENV``) set differently from the server's. The server
never imports what reads the working folder or the environment at import time: matplotlib (its backend),
MuJoCo (``MUJOCO_GL``), the course's own package (a page tells its language by its folder).

Only the standard library is imported at the top, so that the client itself starts in a few milliseconds.
"""
import json
import os
import select
import signal
import socket
import sys

SERVER_ENV = "SPINUP_LITE_KERNEL_SERVER"
PRELOADED = ("numpy", "torch", "gymnasium", "ipykernel.kernelapp")
NEVER_PRELOADED = ("matplotlib", "mujoco", "spinup_lite")
# Read when the preloaded libraries (or the interpreter) start, or deciding which files are imported.
IMPORT_TIME_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "KMP_AFFINITY", "GOMP_CPU_AFFINITY",
                   "PYTHONPATH", "PYTHONHOME", "PYTHONHASHSEED", "PYTHONNOUSERSITE", "PYTHONWARNINGS",
                   "LD_PRELOAD", "LD_LIBRARY_PATH")
FORWARDED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)
MAX_MESSAGE = 1 << 20
POLL_SECONDS = 0.2


def _exit_code(status):
    """A child's wait status as a shell would report it: its exit code, or 128 + the signal that killed it."""
    code = os.waitstatus_to_exitcode(status)
    return code if code >= 0 else 128 - code


# ---------------------------------------------------------------------------------------------------------
# The server


def serve(path):
    import importlib
    import importlib.util

    # Ctrl-C in the terminal reaches the whole process group: pytest stops the server itself (and the server
    # stops when pytest is gone), so no KeyboardInterrupt traceback from here. Kernels get the usual handler back.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    script_dir = sys.path[0]
    for name in PRELOADED:
        importlib.import_module(name)
    loaded = [name for name in NEVER_PRELOADED if name in sys.modules]
    if loaded:   # a library version that imports one of them would change what a page sees: serve nothing
        print("forked_kernel: preloading imported %s; kernels start fresh instead" % ", ".join(loaded),
              file=sys.stderr)
        return 1
    # What a fresh kernel's sys.argv[0] is; looked up once here rather than by every client.
    launcher = importlib.util.find_spec("ipykernel_launcher").origin
    environment = {name: os.environ.get(name) for name in IMPORT_TIME_ENV}
    parent = os.getppid()
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    listener.bind(path + ".tmp")
    listener.listen(16)
    os.rename(path + ".tmp", path)   # appears only once the server accepts: a client never waits on a half-ready one
    clients = {}   # kernel pid -> the connection of its client, which gets the kernel's exit status
    while os.getppid() == parent:
        ready, _, _ = select.select([listener], [], [], POLL_SECONDS)
        if ready:
            connection, _ = listener.accept()
            try:
                message, fds, _, _ = socket.recv_fds(connection, MAX_MESSAGE, 3)
                request = json.loads(message)
            except (OSError, ValueError):
                connection.close()
                continue
            differing = sorted(name for name in IMPORT_TIME_ENV if request["env"].get(name) != environment[name])
            if differing or len(fds) != 3:
                connection.send(json.dumps({"fresh": "differs from the server: %s" % ", ".join(differing)}).encode())
                connection.close()
                for fd in fds:
                    os.close(fd)
                continue
            pid = os.fork()
            if pid == 0:
                listener.close()
                for other in clients.values():
                    other.close()
                _become_kernel(request, fds, connection, script_dir, launcher)   # never returns
            for fd in fds:
                os.close(fd)
            connection.send(json.dumps({"pid": pid}).encode())
            clients[pid] = connection
        while clients:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            connection = clients.pop(pid, None)
            if connection is not None:
                try:
                    connection.send(json.dumps({"exit": _exit_code(status)}).encode())
                except OSError:
                    pass
                connection.close()
    return 0


def _become_kernel(request, fds, connection, script_dir, launcher):
    """In the forked child: take the client's folder, environment and streams, then run ipykernel."""
    import atexit
    import threading

    code = 1
    try:
        os.setsid()
        signal.signal(signal.SIGINT, signal.default_int_handler)
        for target, fd in enumerate(fds):
            os.dup2(fd, target)
            os.close(fd)
        os.chdir(request["cwd"])
        os.environ.clear()
        os.environ.update(request["env"])
        # As ipykernel_launcher: no script folder on sys.path (IPython adds the working folder back itself).
        if sys.path and sys.path[0] == script_dir:
            del sys.path[0]
        sys.argv = [launcher] + request["argv"]
        import numpy   # preloaded: already imported

        numpy.random.seed()   # numpy's global generator was seeded once, in the server

        def die_with_client():
            try:
                connection.recv(1)   # returns when the client's end closes
            except OSError:
                pass
            os.killpg(0, signal.SIGKILL)

        threading.Thread(target=die_with_client, daemon=True).start()
        from ipykernel import kernelapp

        kernelapp.launch_new_instance(argv=request["argv"])
        code = 0
    except SystemExit as stop:
        code = stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)
    except BaseException:
        import traceback

        traceback.print_exc()
    finally:
        atexit._run_exitfuncs()
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:
                pass
        os._exit(code)


# ---------------------------------------------------------------------------------------------------------
# The client


def _fresh_kernel(argv):
    os.execv(sys.executable, [sys.executable, "-m", "ipykernel_launcher"] + argv)


def kernel(argv):
    path = os.environ.get(SERVER_ENV)
    if not path or not os.path.exists(path):
        _fresh_kernel(argv)
    request = dict(argv=argv, cwd=os.getcwd(), env=dict(os.environ))
    server = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    try:
        server.connect(path)
        socket.send_fds(server, [json.dumps(request).encode()], [0, 1, 2])
        reply = json.loads(server.recv(MAX_MESSAGE) or b"{}")
    except (OSError, ValueError):
        reply = {}
    if "pid" not in reply:
        server.close()
        _fresh_kernel(argv)
    pid = reply["pid"]

    def forward(signum, frame):
        try:
            os.kill(pid, signum)
        except ProcessLookupError:
            pass

    for signum in FORWARDED_SIGNALS:
        signal.signal(signum, forward)
    parent = os.getppid()
    while True:
        ready, _, _ = select.select([server], [], [], 1.0)
        if ready:
            message = server.recv(MAX_MESSAGE)
            return json.loads(message)["exit"] if message else 1
        if os.getppid() != parent:   # whoever started the kernel is gone: so is the kernel
            forward(signal.SIGKILL, None)
            return 1


def main(argv):
    if len(argv) == 2 and argv[0] == "serve":
        return serve(argv[1])
    if argv[:1] == ["kernel"]:
        return kernel(argv[1:])
    print("usage: forked_kernel.py serve SOCKET | kernel -f CONNECTION_FILE", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
