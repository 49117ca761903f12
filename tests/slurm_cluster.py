"""A single-node SLURM cluster for the tests, started as root from Debian's packages and stopped at the end.

``slurm_cluster`` (a session fixture, registered in conftest.py) starts five daemons in the foreground, each with
its config, state, sockets and logs in one temporary directory; the system's ``/etc/slurm``, ``/etc/munge`` and any
daemon already running are left alone (every port is a free one, every socket a private one):

* ``munged``, with a fresh key: SLURM's authentication;
* ``mariadbd`` (a fresh data directory, listening on 127.0.0.1 only) and ``slurmdbd`` on it: the accounting every
  real cluster has. submitit follows its jobs with ``sacct``; without accounting each of its polls logs
  ``Bypassing sacct error ...`` and a job that dies without writing its result (cancelled, or killed for memory)
  is waited for forever;
* ``slurmctld`` and ``slurmd``: one node, ``localhost``, with this machine's cores and memory, in one partition,
  ``cpu`` (docs/slurm.md's SLURM command names it). No cgroups (``proctrack/linuxproc``, ``task/none``): nothing
  is enforced, which a test of the launcher does not need.

Clients (``sbatch``, ``squeue``, ``sacct`` and the launcher, which calls them) find this cluster through
``SLURM_CONF``: ``cluster.env`` is the environment to run them with, ``cluster.use(monkeypatch)`` sets it.

Without the packages the fixture skips, naming what is missing and the ``apt-get`` line that installs it
(``.ci/run`` does); with ``TRACKING_RL_REQUIRE_SLURM=1`` (``.ci/run`` sets it) a missing cluster fails instead, so
CI cannot pass by skipping. A daemon that does not come up fails the fixture with its log's tail.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import secrets
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

CLUSTER = "trackingrl"
NODE = "localhost"
PARTITION = "cpu"
#: binary -> the Debian package that has it
BINARIES = {"munged": "munge", "mariadb-install-db": "mariadb-server", "mariadbd": "mariadb-server",
            "slurmdbd": "slurmdbd", "slurmctld": "slurmctld", "slurmd": "slurmd", "sbatch": "slurm-client",
            "sacct": "slurm-client", "sacctmgr": "slurm-client"}
APT = "apt-get install -y slurm-wlm slurmdbd munge mariadb-server"
REQUIRE = "TRACKING_RL_REQUIRE_SLURM"
SEARCH_PATH = os.pathsep.join([os.environ.get("PATH", ""), "/usr/sbin", "/sbin", "/usr/bin"])
START_TIMEOUT_S = 90
#: the variables of an enclosing SLURM job (pytest run inside one), which would steer our clients elsewhere
FOREIGN = ("SLURM_", "SBATCH_", "SALLOC_", "SRUN_")
SMALL_DB = ["--innodb-buffer-pool-size=64M", "--innodb-log-file-size=8M"]
#: pytest-xdist: the tests that use the cluster carry ``pytest.mark.xdist_group(XDIST_GROUP)``, so that under
#: ``--dist loadgroup`` (pyproject.toml) one worker runs them all and the cluster starts once
XDIST_GROUP = "slurm"


def which(name: str) -> str | None:
    return shutil.which(name, path=SEARCH_PATH)


def unavailable() -> str | None:
    """Why no cluster can be started here, or None."""
    missing = [b for b in BINARIES if which(b) is None]
    if missing:
        packages = sorted({BINARIES[b] for b in missing})
        return f"needs a single-node SLURM: {', '.join(missing)} not found (packages {', '.join(packages)}; {APT})"
    if os.geteuid() != 0:
        return "needs a single-node SLURM, whose daemons (slurmd runs the jobs) this fixture starts as root"
    return None


def skip_reason() -> str | None:
    """Why a test that needs the cluster skips here: None where it can start, and where it must (``REQUIRE``)."""
    return None if os.environ.get(REQUIRE) == "1" else unavailable()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _accepts(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(1)
        return s.connect_ex(("127.0.0.1", port)) == 0


def _tail(path: Path, n: int = 25) -> str:
    if not path.is_file():
        return f"({path.name}: none)"
    lines = path.read_text(errors="replace").splitlines()
    return f"--- {path.name} (last {min(n, len(lines))} lines)\n" + "\n".join(lines[-n:])


def _machine() -> tuple[int, int]:
    """This machine's cores (those this process may use) and memory in MB, 90 % of it (the node's RealMemory)."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    with open("/proc/meminfo") as f:
        kb = next(int(line.split()[1]) for line in f if line.startswith("MemTotal:"))
    return cpus, int(kb / 1024 * 0.9)


class SlurmCluster:
    """The daemons, their files under ``root`` and the environment for clients."""

    def __init__(self, root: Path):
        self.root = root
        self.conf = root / "slurm.conf"
        self.partition, self.node, self.name = PARTITION, NODE, CLUSTER
        self.cpus, self.memory_mb = _machine()
        self.ports = {k: _free_port() for k in ("mariadb", "slurmdbd", "slurmctld", "slurmd")}
        self.procs: dict[str, subprocess.Popen] = {}
        env = {k: v for k, v in os.environ.items() if not k.startswith(FOREIGN)}
        env["SLURM_CONF"] = str(self.conf)
        env["PATH"] = SEARCH_PATH
        self.env = env

    # -- clients --------------------------------------------------------------------------------------------
    def use(self, monkeypatch) -> None:
        """Point this process's environment (and so its children's) at the cluster, for one test."""
        for key in [k for k in os.environ if k.startswith(FOREIGN)]:
            monkeypatch.delenv(key)
        monkeypatch.setenv("SLURM_CONF", self.env["SLURM_CONF"])
        monkeypatch.setenv("PATH", self.env["PATH"])

    def run(self, *cmd: str, timeout: float = 30) -> subprocess.CompletedProcess:
        return subprocess.run(list(cmd), env=self.env, capture_output=True, text=True, timeout=timeout, check=False)

    def diagnostics(self) -> str:
        """The queue, the node and the daemons' log tails: what a failed test shows."""
        out = []
        for cmd in (["sinfo", "-N", "-l"], ["squeue", "-l"], ["sacct", "-a", "-o", "JobID,JobName,State,ExitCode,Elapsed"]):
            try:
                p = self.run(*cmd, timeout=10)
                out.append(f"$ {' '.join(cmd)}\n{p.stdout}{p.stderr}")
            except (OSError, subprocess.TimeoutExpired) as e:
                out.append(f"$ {' '.join(cmd)}: {e}")
        for name in ("slurmctld.log", "slurmd.log", "slurmdbd.log", "mariadb.log", "munged.log"):
            out.append(_tail(self.root / name))
        return "\n".join(out)

    # -- start / stop ---------------------------------------------------------------------------------------
    def _write_configs(self) -> None:
        r, p = self.root, self.ports
        for sub in ("munge-key", "munge", "db", "ctld", "spool"):
            (r / sub).mkdir()
        (r / "munge-key").chmod(0o700)
        (r / "munge").chmod(0o755)  # munged wants its socket's directory open to all
        key = r / "munge-key" / "munge.key"
        key.write_bytes(secrets.token_bytes(1024))
        key.chmod(0o600)
        password = secrets.token_hex(16)
        (r / "init.sql").write_text(f"CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY '{password}';\n"
                                    "GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';\n")
        (r / "plugstack.conf").write_text("")
        munge_socket = r / "munge" / "munge.socket"
        common = f"""\
AuthType=auth/munge
AuthInfo=socket={munge_socket}
SlurmUser=root
"""
        dbd = r / "slurmdbd.conf"  # slurmdbd reads the one beside $SLURM_CONF; it must be private to SlurmUser
        dbd.write_text(common + f"""\
DbdHost=localhost
DbdPort={p['slurmdbd']}
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort={p['mariadb']}
StorageUser=slurm
StoragePass={password}
StorageLoc=slurm_acct_db
LogFile={r / 'slurmdbd.log'}
PidFile={r / 'slurmdbd.pid'}
""")
        dbd.chmod(0o600)
        self.conf.write_text(common + f"""\
ClusterName={self.name}
SlurmctldHost=localhost
SlurmdUser=root
SlurmctldPort={p['slurmctld']}
SlurmdPort={p['slurmd']}
CredType=cred/munge
StateSaveLocation={r / 'ctld'}
SlurmdSpoolDir={r / 'spool'}
SlurmctldPidFile={r / 'slurmctld.pid'}
SlurmdPidFile={r / 'slurmd.pid'}
SlurmctldLogFile={r / 'slurmctld.log'}
SlurmdLogFile={r / 'slurmd.log'}
PlugStackConfig={r / 'plugstack.conf'}
MailProg=/bin/true
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoragePort={p['slurmdbd']}
AccountingStoragePass={munge_socket}
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=10
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
MpiDefault=none
ReturnToService=2
SlurmdParameters=config_overrides
KillWait=5
NodeName={self.node} NodeAddr=127.0.0.1 CPUs={self.cpus} RealMemory={self.memory_mb} State=UNKNOWN
PartitionName={self.partition} Nodes={self.node} Default=YES MaxTime=INFINITE State=UP
""")

    def _spawn(self, name: str, *cmd: str) -> None:
        # a session of their own: a ^C to pytest reaches pytest, whose teardown then stops them in order
        with open(self.root / f"{name}.out", "wb") as out:
            self.procs[name] = subprocess.Popen(list(cmd), env=self.env, stdout=out, stderr=subprocess.STDOUT,
                                                stdin=subprocess.DEVNULL, cwd=self.root, start_new_session=True)

    def _wait(self, what: str, ready, log: str, timeout: float = START_TIMEOUT_S) -> None:
        deadline = time.monotonic() + timeout
        while True:
            for name, proc in self.procs.items():
                if proc.poll() is not None:
                    raise RuntimeError(f"{name} exited ({proc.returncode}) while waiting for {what}\n"
                                       f"{_tail(self.root / f'{name}.out')}\n{_tail(self.root / log)}")
            if ready():
                return
            if time.monotonic() > deadline:
                raise RuntimeError(f"no {what} after {timeout:.0f} s\n{self.diagnostics()}")
            time.sleep(0.25)

    def _ok(self, *cmd: str, want: str = "") -> bool:
        try:
            p = self.run(*cmd, timeout=10)
        except subprocess.TimeoutExpired:
            return False
        return p.returncode == 0 and want in p.stdout

    def start(self) -> None:
        r = self.root
        self._write_configs()
        self._spawn("munged", which("munged"), "--foreground", "--force", f"--key-file={r / 'munge-key' / 'munge.key'}",
                    f"--socket={r / 'munge' / 'munge.socket'}", f"--pid-file={r / 'munge' / 'munged.pid'}",
                    f"--log-file={r / 'munged.log'}", f"--seed-file={r / 'munge-key' / 'munged.seed'}")
        self._wait("munge socket", lambda: (r / "munge" / "munge.socket").exists(), "munged.log")

        data = r / "db" / "data"
        init = subprocess.run([which("mariadb-install-db"), "--no-defaults", f"--datadir={data}", "--user=root",
                               "--auth-root-authentication-method=socket", "--skip-test-db", *SMALL_DB],
                              env=self.env, capture_output=True, text=True, timeout=120, check=False)
        if init.returncode != 0:
            raise RuntimeError(f"mariadb-install-db failed ({init.returncode}):\n{init.stdout[-2000:]}{init.stderr[-2000:]}")
        self._spawn("mariadb", which("mariadbd"), "--no-defaults", f"--datadir={data}", "--user=root",
                    f"--socket={r / 'db' / 'mysqld.sock'}", "--bind-address=127.0.0.1", f"--port={self.ports['mariadb']}",
                    "--skip-name-resolve", f"--pid-file={r / 'db' / 'mysqld.pid'}", f"--log-error={r / 'mariadb.log'}",
                    f"--init-file={r / 'init.sql'}", "--innodb-lock-wait-timeout=900", *SMALL_DB)
        self._wait("database", lambda: _accepts(self.ports["mariadb"]), "mariadb.log")

        self._spawn("slurmdbd", which("slurmdbd"), "-D")
        self._wait("slurmdbd", lambda: _accepts(self.ports["slurmdbd"]), "slurmdbd.log")
        self._spawn("slurmctld", which("slurmctld"), "-D")
        self._wait("slurmctld", lambda: self._ok("scontrol", "ping", want="UP"), "slurmctld.log")
        self._spawn("slurmd", which("slurmd"), "-D", "-N", self.node)
        self._wait(f"idle node {self.node}",
                   lambda: self._ok("sinfo", "-h", "-N", "-n", self.node, "-o", "%T", want="idle"), "slurmd.log")
        # slurmctld registers the cluster with slurmdbd: from then on sacct answers for its jobs
        self._wait(f"cluster {self.name} in the accounting",
                   lambda: self._ok("sacctmgr", "-n", "-P", "show", "cluster", "format=cluster", want=self.name),
                   "slurmdbd.log")

    def stop(self) -> None:
        """Cancel what is left in the queue, then stop the daemons, the last started first."""
        if "slurmctld" in self.procs and self.procs["slurmctld"].poll() is None:
            try:
                jobs = self.run("squeue", "-h", "-o", "%i", timeout=10).stdout.split()
                if jobs:
                    self.run("scancel", *jobs, timeout=10)
                    deadline = time.monotonic() + 20
                    while time.monotonic() < deadline and self.run("squeue", "-h", timeout=10).stdout.strip():
                        time.sleep(0.5)
            except (OSError, subprocess.TimeoutExpired):
                pass
        for name in reversed(list(self.procs)):
            proc = self.procs[name]
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(timeout=10)
        self.procs.clear()
        shutil.rmtree(self.root / "db" / "data", ignore_errors=True)  # the database (~200 MB); the logs stay


def _root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("slurm")
    if len(str(root)) > 60:  # a unix socket's path has at most 107 bytes
        root = Path(tempfile.mkdtemp(prefix="slurm-"))
    return root


@contextlib.contextmanager
def _one_at_a_time(tmp_path_factory):
    """Under pytest-xdist, the cluster of one worker at a time: its workers share their basetemp's parent, and a
    second worker that needs a cluster (the tests were not grouped, ``XDIST_GROUP``) waits for the first to stop its
    own rather than start a second set of daemons beside it."""
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        yield
        return
    with open(tmp_path_factory.getbasetemp().parent / "slurm_cluster.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        yield


@pytest.fixture(scope="session")
def slurm_cluster(tmp_path_factory):
    """A running single-node SLURM (see the module's docstring), stopped at the end of the session."""
    reason = unavailable()
    if reason and skip_reason() is None:
        pytest.fail(f"{REQUIRE}=1, but this test {reason}")
    if reason:
        pytest.skip(reason)
    with _one_at_a_time(tmp_path_factory):
        cluster = SlurmCluster(_root(tmp_path_factory))
        try:
            t0 = time.monotonic()
            cluster.start()
            cluster.start_s = time.monotonic() - t0
            yield cluster
        finally:
            cluster.stop()
