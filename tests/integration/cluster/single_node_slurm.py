"""A real single-node Slurm: munged, slurmctld and slurmd (Debian's munge and slurm-wlm) on their
own key, sockets, ports, state and logs in a temporary folder, started as root and stopped by the
pids started here. SLURM_CONF (Slurm.env) points every Slurm command at that config, so nothing
system-wide is read or touched. Used by the cluster tests (conftest.py) and by
bench/bench_cluster.py."""
import contextlib
import os
import pathlib
import shutil
import socket
import subprocess
import tempfile
import time

DAEMONS = ("munged", "slurmctld", "slurmd")
COMMANDS = ("sbatch", "squeue", "scontrol", "scancel", "sinfo")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def find(name):
    return shutil.which(name) or shutil.which(name, path="/usr/sbin:/sbin")


class Slurm:
    """The running test cluster: its environment and the few queries the tests need."""

    def __init__(self, root: pathlib.Path):
        self.root = root
        self.env = dict(os.environ, SLURM_CONF=str(root / "slurm.conf"))
        for k in list(self.env):  # a surrounding allocation must not leak into ours
            if k.startswith("SLURM_") and k != "SLURM_CONF":
                del self.env[k]

    def run(self, *cmd, check=True, timeout=60):
        r = subprocess.run([str(c) for c in cmd], env=self.env, capture_output=True, text=True,
                           timeout=timeout)
        if check and r.returncode != 0:
            raise AssertionError(f"{cmd}: exit {r.returncode}\n{r.stdout}\n{r.stderr}")
        return r

    def states(self, job_id):
        """{array task or job id: state} of a job (kept by slurmctld for MinJobAge)."""
        r = self.run("scontrol", "-o", "show", "job", job_id, check=False)
        out = {}
        for line in r.stdout.splitlines():
            fields = dict(f.split("=", 1) for f in line.split() if "=" in f)
            key = fields.get("ArrayTaskId", fields.get("JobId"))
            out[key] = fields.get("JobState")
        return out

    def wait_done(self, job_id, timeout=120):
        """Waits until no task of the job is pending or running; returns the final states."""
        if not self.states(job_id):
            raise AssertionError(f"no job {job_id} in this cluster")
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            s = self.states(job_id)
            if s and not any(v in ("PENDING", "RUNNING", "CONFIGURING", "COMPLETING")
                             for v in s.values()):
                return s
            time.sleep(0.2)
        raise AssertionError(f"job {job_id} not done after {timeout} s: {self.states(job_id)}\n"
                             + self.logs())

    def logs(self):
        return "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-3000:]}"
                         for p in sorted((self.root / "log").glob("*")))


def write_config(root: pathlib.Path):
    cpus = os.cpu_count() or 1
    (root / "slurm.conf").write_text(f"""\
# The single-node test cluster (tests/integration/cluster/conftest.py).
ClusterName=duavtest
SlurmctldHost=localhost
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={root}/munge/munge.socket
CredType=cred/munge
StateSaveLocation={root}/state
SlurmdSpoolDir={root}/spool
SlurmctldPidFile={root}/slurmctld.pid
SlurmdPidFile={root}/slurmd.pid
SlurmctldLogFile={root}/log/slurmctld.log
SlurmdLogFile={root}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
MailProg=/bin/true
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
MinJobAge=600
KillWait=5
NodeName=localhost NodeHostname={socket.gethostname()} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN
PartitionName=duav Nodes=localhost Default=YES MaxTime=INFINITE State=UP
""")


class Unavailable(Exception):
    """Why this machine cannot run the single-node Slurm."""


def unavailable_reason():
    if os.geteuid() != 0:
        return "the single-node Slurm runs its daemons as root: run as root"
    missing = [n for n in DAEMONS + COMMANDS if not find(n)]
    if missing:
        return f"missing {', '.join(missing)}: install munge and slurm-wlm (scripts/setup.sh)"
    return None


@contextlib.contextmanager
def single_node_slurm():
    """Starts the cluster, yields its Slurm, and stops it. Raises Unavailable first if it cannot."""
    reason = unavailable_reason()
    if reason:
        raise Unavailable(reason)
    # munged requires every folder above its socket to be searchable by all, and its own to be
    # writable by its owner only.
    root = pathlib.Path(tempfile.mkdtemp(prefix="duav-slurm-"))
    root.chmod(0o711)
    for d in ("munge", "state", "spool", "log"):
        (root / d).mkdir(mode=0o755)
    (root / "munge" / "munge.key").write_bytes(os.urandom(1024))
    (root / "munge" / "munge.key").chmod(0o600)
    write_config(root)
    cluster = Slurm(root)
    conf = str(root / "slurm.conf")
    started = []
    try:
        with open(root / "log" / "munged.out", "w") as out:
            started.append(subprocess.Popen(
                [find("munged"), "--foreground", f"--key-file={root}/munge/munge.key",
                 f"--socket={root}/munge/munge.socket", f"--pid-file={root}/munge/munged.pid",
                 f"--log-file={root}/log/munged.log", f"--seed-file={root}/munge/munged.seed"],
                stdout=out, stderr=subprocess.STDOUT))
        deadline = time.monotonic() + 10
        while not (root / "munge" / "munge.socket").exists():
            assert time.monotonic() < deadline and started[0].poll() is None, cluster.logs()
            time.sleep(0.05)
        # -D: in the foreground, so that the pid is the one Popen started; -i: no old state.
        with open(root / "log" / "slurmctld.out", "w") as out:
            started.append(subprocess.Popen([find("slurmctld"), "-D", "-i", "-f", conf],
                                            env=cluster.env, stdout=out, stderr=subprocess.STDOUT))
        with open(root / "log" / "slurmd.out", "w") as out:
            started.append(subprocess.Popen([find("slurmd"), "-D", "-N", "localhost", "-f", conf],
                                            env=cluster.env, stdout=out, stderr=subprocess.STDOUT))
        deadline = time.monotonic() + 30
        while True:
            r = cluster.run("sinfo", "-h", "-N", "-o", "%t", check=False, timeout=10)
            if r.returncode == 0 and r.stdout.strip() == "idle":
                break
            if time.monotonic() > deadline or any(p.poll() is not None for p in started):
                raise AssertionError("the test cluster did not come up:\n" + cluster.logs())
            time.sleep(0.2)
        yield cluster
    finally:
        # Nothing of ours may outlive the test: cancel what is left, then stop the daemons by
        # the pids started above (slurmd and slurmctld before munged, which they use).
        if len(started) == 3:
            cluster.run("scancel", "--full", "--user=root", check=False, timeout=10)
            deadline = time.monotonic() + 20
            while (time.monotonic() < deadline and
                   cluster.run("squeue", "-h", check=False, timeout=10).stdout.strip()):
                time.sleep(0.2)
        for p in reversed(started):
            p.terminate()
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        shutil.rmtree(root, ignore_errors=True)
