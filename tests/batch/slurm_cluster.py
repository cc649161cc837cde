"""A real single-node Slurm cluster on loopback for the batch tests: munged, slurmctld and slurmd
(Debian's slurm-wlm 22.05 and munge) configured in a temporary folder, started as root, stopped by
stop(). Nothing outside the folder is touched: the daemons' sockets, state, spool, logs and PID
files live there, the ports are free ones, and clients find the cluster through SLURM_CONF.
"""

import os
import shutil
import socket
import subprocess
import time


class Unavailable(Exception):
    """The cluster cannot run here; the message says why (the test skips with it)."""


def _free_ports(n):
    socks, ports = [], []
    for _ in range(n):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        socks.append(s)
        ports.append(s.getsockname()[1])
    for s in socks:
        s.close()
    return ports


def _tail(path, n=15):
    try:
        with open(path, errors="replace") as f:
            return "".join(f.readlines()[-n:])
    except OSError:
        return "(no %s)\n" % path


class SlurmCluster:
    def __init__(self, folder):
        self.dir = os.path.abspath(folder)
        self.conf = os.path.join(self.dir, "slurm.conf")
        self.env = dict(os.environ, SLURM_CONF=self.conf)
        self.started = []

    def start(self):
        if os.geteuid() != 0:
            raise Unavailable("slurmd and munged run as root here; this test is not root")
        for exe in ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "scontrol", "sinfo"):
            if not shutil.which(exe):
                raise Unavailable("%s is not installed (Debian: slurmctld slurmd slurm-client "
                                  "munge; ./facemo deps installs them)" % exe)
        shutil.rmtree(self.dir, ignore_errors=True)
        munge = os.path.join(self.dir, "munge")
        for d in ("munge", "state", "spool", "log"):
            os.makedirs(os.path.join(self.dir, d))
        os.chmod(munge, 0o755)
        key = os.path.join(munge, "munge.key")
        subprocess.run(["mungekey", "--create", "--keyfile=" + key], check=True,
                       capture_output=True)
        os.chmod(key, 0o600)
        self.munge_socket = os.path.join(munge, "munge.socket")
        self._run("munged", ["munged", "--socket=" + self.munge_socket, "--key-file=" + key,
                             "--log-file=" + os.path.join(munge, "munged.log"),
                             "--pid-file=" + os.path.join(munge, "munged.pid"),
                             "--seed-file=" + os.path.join(munge, "munged.seed"), "--force"],
                  os.path.join(munge, "munged.log"))
        self.started.append(os.path.join(munge, "munged.pid"))
        host = socket.gethostname().split(".")[0]
        ctl_port, d_port = _free_ports(2)
        with open("/proc/meminfo") as f:
            mem_mb = int(f.readline().split()[1]) // 1024
        d = self.dir
        with open(self.conf, "w") as f:
            f.write(f"""# A single-node cluster for facemo's batch tests (tests/batch/slurm_cluster.py).
ClusterName=facemo-test
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctl_port}
SlurmdPort={d_port}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={self.munge_socket}
SlurmUser=root
SlurmdUser=root
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/log/slurmctld.log
SlurmdLogFile={d}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName={host} NodeAddr=127.0.0.1 CPUs={os.cpu_count()} RealMemory={mem_mb // 2} State=UNKNOWN
PartitionName=facemo Nodes={host} Default=YES MaxTime=INFINITE State=UP
""")
        self._run("slurmctld", ["slurmctld", "-f", self.conf],
                  os.path.join(d, "log", "slurmctld.log"))
        self.started.append(os.path.join(d, "slurmctld.pid"))
        self._run("slurmd", ["slurmd", "-f", self.conf, "-N", host],
                  os.path.join(d, "log", "slurmd.log"))
        self.started.append(os.path.join(d, "slurmd.pid"))
        deadline = time.time() + 30
        while time.time() < deadline:
            r = subprocess.run(["sinfo", "-h", "-N", "-o", "%t"], env=self.env,
                               capture_output=True, text=True)
            if r.returncode == 0 and r.stdout.strip() in ("idle", "mix", "alloc"):
                return self
            time.sleep(0.5)
        raise Unavailable("slurmd did not register with slurmctld within 30 s (sinfo: %r)\n"
                          "slurmctld.log:\n%sslurmd.log:\n%s" % (
                              r.stdout.strip() or r.stderr.strip(),
                              _tail(os.path.join(d, "log", "slurmctld.log")),
                              _tail(os.path.join(d, "log", "slurmd.log"))))

    def _run(self, name, command, log):
        r = subprocess.run(command, env=self.env, capture_output=True, text=True)
        if r.returncode != 0:
            raise Unavailable("%s did not start (exit %d): %s\n%s" % (
                name, r.returncode, (r.stderr or r.stdout).strip(), _tail(log)))

    def stop(self):
        subprocess.run(["scontrol", "shutdown"], env=self.env, capture_output=True)
        deadline = time.time() + 15
        for pid_file in reversed(self.started):
            try:
                with open(pid_file) as f:
                    pid = int(f.read().strip())
            except (OSError, ValueError):
                continue
            while time.time() < deadline:
                try:
                    os.kill(pid, 0 if "slurm" in pid_file else 15)
                except ProcessLookupError:
                    break
                time.sleep(0.2)
            else:
                try:
                    os.kill(pid, 9)
                except ProcessLookupError:
                    pass
