"""scripts/book/forked_kernel.py: a kernel forked from the warm server starts as a fresh kernel would (its own
folder, environment, import path, process group and random state), only with torch already imported; Jupyter's
interrupt reaches it; a kernel manager's kill takes it and its children down; where the environment differs in
what acts at import time, a fresh kernel starts instead.

Each test starts kernels with jupyter_client, as nbval does, from a kernelspec whose command is the client."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import KernelManager

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts" / "book"
sys.path.insert(0, str(SCRIPTS))
import forked_kernel  # noqa: E402

REPORT = ("import json, os, sys, numpy\n"
          "print(json.dumps(dict(preloaded=sorted(m for m in ('torch', 'gymnasium', 'matplotlib', 'mujoco', "
          "'spinup_lite') if m in sys.modules), cwd=os.getcwd(), path=sys.path, pid=os.getpid(), "
          "group=os.getpgid(0), probe=os.environ.get('FORKED_KERNEL_PROBE'), random=numpy.random.random())))")


def wait_for_socket(path, process=None, seconds=120):
    """Until the server at ``path`` accepts (its socket appears once it does); fails at once if ``process``, the
    server, has ended."""
    deadline = time.time() + seconds
    while not os.path.exists(path) and time.time() < deadline:
        assert process is None or process.poll() is None, "the server ended before it accepted"
        time.sleep(0.1)
    assert os.path.exists(path), "the server did not start"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """The warm server, as nbval_cache.py starts it; yields its socket's path once it accepts."""
    path = str(tmp_path_factory.mktemp("server") / "server")
    process = subprocess.Popen([sys.executable, str(SCRIPTS / "forked_kernel.py"), "serve", path])
    wait_for_socket(path, process)
    yield path
    process.terminate()
    process.wait()


@pytest.fixture
def start_kernel(tmp_path, server):
    """``start_kernel(cwd, **env)``: a started KernelManager whose kernel comes from ``server`` (unless ``env``
    says otherwise) and a blocking client; every kernel is shut down after the test."""
    spec = tmp_path / "kernels" / "forked"
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps(dict(
        argv=[sys.executable, str(SCRIPTS / "forked_kernel.py"), "kernel", "-f", "{connection_file}"],
        display_name="forked", language="python")))
    started = []

    def start(cwd, **env):
        manager = KernelManager(kernel_name="forked",
                                kernel_spec_manager=KernelSpecManager(kernel_dirs=[str(tmp_path / "kernels")]))
        manager.start_kernel(cwd=str(cwd), env={**os.environ, forked_kernel.SERVER_ENV: server, **env})
        client = manager.client()
        client.start_channels()
        client.wait_for_ready(timeout=60)
        started.append((manager, client))
        return manager, client

    yield start
    for manager, client in started:
        client.stop_channels()
        if manager.is_alive():
            manager.shutdown_kernel(now=True)


def run(client, code, timeout=60):
    """``(reply content, what the cell printed)``."""
    printed = []

    def output(message):
        if message["msg_type"] == "stream":
            printed.append(message["content"]["text"])

    reply = client.execute_interactive(code, timeout=timeout, output_hook=output)
    return reply["content"], "".join(printed)


def report(client):
    content, printed = run(client, REPORT)
    assert content["status"] == "ok", content
    return json.loads(printed)


def gone(pid, seconds=10):
    """Whether process ``pid`` ends within ``seconds`` (a zombie, dead but not yet reaped, counts as ended)."""
    deadline = time.time() + seconds
    while time.time() < deadline:
        try:
            with open("/proc/%d/stat" % pid) as f:
                if f.read().rsplit(")", 1)[1].split()[0] == "Z":
                    return True
        except FileNotFoundError:
            return True
        time.sleep(0.1)
    return False


def test_a_forked_kernel_starts_like_a_fresh_one_with_torch_imported(tmp_path, start_kernel):
    folders = [tmp_path / "en", tmp_path / "zh"]
    reports = []
    for folder in folders:
        folder.mkdir()
        reports.append(report(start_kernel(folder, FORKED_KERNEL_PROBE=folder.name)[1]))
    fresh = report(start_kernel(folders[0], **{forked_kernel.SERVER_ENV: ""})[1])
    assert fresh["preloaded"] == []            # a fresh kernel imports none of them by itself
    for folder, seen in zip(folders, reports):
        assert seen["preloaded"] == ["gymnasium", "torch"]   # never matplotlib, MuJoCo or the course package
        assert seen["cwd"] == str(folder) and seen["probe"] == folder.name
        assert seen["group"] == seen["pid"]    # a process group of its own, as Jupyter starts a kernel
        assert str(SCRIPTS) not in seen["path"]
        assert [p for p in seen["path"] if p not in ("", seen["cwd"])] \
            == [p for p in fresh["path"] if p not in ("", fresh["cwd"])]
    assert reports[0]["pid"] != reports[1]["pid"]
    assert reports[0]["random"] != reports[1]["random"], "numpy's global generator is reseeded in each kernel"


def test_an_interrupt_reaches_a_forked_kernel_and_it_carries_on(tmp_path, start_kernel):
    manager, client = start_kernel(tmp_path)
    assert report(client)["preloaded"] == ["gymnasium", "torch"]
    message_id = client.execute("import time\ntime.sleep(60)")
    time.sleep(1.0)
    started = time.time()
    manager.interrupt_kernel()
    while True:
        reply = client.get_shell_msg(timeout=20)
        if reply["parent_header"].get("msg_id") == message_id:
            break
    assert reply["content"]["status"] == "error" and reply["content"]["ename"] == "KeyboardInterrupt"
    assert time.time() - started < 10
    content, printed = run(client, "print(6 * 7)")
    assert content["status"] == "ok" and printed == "42\n"


def test_killing_the_kernel_takes_its_children_with_it(tmp_path, start_kernel):
    manager, client = start_kernel(tmp_path)
    content, printed = run(client, "import os, subprocess\nchild = subprocess.Popen(['sleep', '300'])\n"
                                   "print(os.getpid(), child.pid)")
    assert content["status"] == "ok"
    kernel_pid, child_pid = map(int, printed.split())
    manager.shutdown_kernel(now=True)          # what nbval does at the end of a notebook: SIGKILL to the client
    assert gone(kernel_pid) and gone(child_pid)


def test_a_graceful_shutdown_ends_the_client_with_the_kernels_status(tmp_path, start_kernel):
    manager, client = start_kernel(tmp_path)
    kernel_pid = report(client)["pid"]
    manager.shutdown_kernel(now=False)         # a shutdown request: the kernel exits by itself
    assert gone(kernel_pid)
    assert manager.provisioner is None or not manager.is_alive()


def test_an_environment_that_acts_at_import_time_gets_a_fresh_kernel(tmp_path, start_kernel):
    threads = "2" if os.environ.get("OMP_NUM_THREADS") != "2" else "3"
    assert report(start_kernel(tmp_path, OMP_NUM_THREADS=threads)[1])["preloaded"] == []


def test_the_server_stops_when_the_process_that_started_it_is_gone(tmp_path):
    path = str(tmp_path / "server")
    starter = subprocess.Popen([sys.executable, "-c", "import subprocess, sys, time; p = subprocess.Popen("
                                "[sys.executable, sys.argv[1], 'serve', sys.argv[2]]); print(p.pid, flush=True); "
                                "time.sleep(300)", str(SCRIPTS / "forked_kernel.py"), path],
                               stdout=subprocess.PIPE, text=True)
    server_pid = int(starter.stdout.readline())
    wait_for_socket(path)
    starter.kill()
    starter.wait()
    assert gone(server_pid, seconds=10)
