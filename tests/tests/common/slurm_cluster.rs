//! A single-node Slurm cluster of the test's own (issue 16): a fresh munge key, a slurm.conf in
//! a temporary folder with this machine's hostname as the one node (2 CPUs, proctrack/linuxproc,
//! task/none, no accounting), and munged, slurmctld and slurmd started in the foreground as
//! children of the test and stopped by their pids. What worked by hand on Debian 12's
//! slurm-wlm 22.05.8 and munge 0.5.15, as root:
//! - munged needs `--force` as root and its own key, socket, pid, log and seed files;
//!   slurm.conf points at the socket with `AuthInfo=socket=...`;
//! - private ports (the controller's and slurmd's) so that a system Slurm is not disturbed;
//! - `MinJobAge=3600` keeps finished jobs in squeue, which is all the state there is without
//!   accounting (sacct says "Slurm accounting storage is disabled");
//! - `SlurmdParameters=config_overrides`: the node has the 2 CPUs of slurm.conf whatever the
//!   machine has (a machine with fewer would otherwise be drained as "Low CPUs");
//! - the daemons run as the current user (SlurmUser, SlurmdUser), so root is not needed for
//!   Slurm itself (checked by hand as `nobody`: the node came up and `srun hostname` ran).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub const DAEMONS: [&str; 3] = ["/usr/sbin/munged", "/usr/sbin/slurmctld", "/usr/sbin/slurmd"];

/// Whether Slurm is installed. Without it the Slurm tests skip loudly, unless
/// `RTM_REQUIRE_SLURM` is set (as `.ci/run` does after installing it), where they fail.
pub fn available() -> bool {
    let missing: Vec<&str> = DAEMONS
        .iter()
        .chain(&["/usr/bin/sbatch", "/usr/bin/squeue", "/usr/bin/sinfo", "/usr/bin/scancel"])
        .copied()
        .filter(|p| !Path::new(p).is_file())
        .collect();
    if missing.is_empty() {
        return true;
    }
    let message =
        format!("Slurm is not installed (missing {}): `apt-get install -y slurm-wlm munge`", missing.join(", "));
    assert!(
        std::env::var_os("RTM_REQUIRE_SLURM").is_none(),
        "{message}; RTM_REQUIRE_SLURM is set, so this is a failure"
    );
    eprintln!("\n!!!!!!!! SKIPPED: {message} !!!!!!!!\n");
    false
}

pub struct Cluster {
    pub dir: PathBuf,
    pub conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).map(|a| a.port()).expect("a free port")
}

fn output(program: &str, args: &[&str]) -> String {
    Command::new(program)
        .args(args)
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

/// Waits up to `limit` for `ready`; false if it never was.
fn wait_for(limit: Duration, mut ready: impl FnMut() -> bool) -> bool {
    let started = Instant::now();
    while started.elapsed() < limit {
        if ready() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    false
}

impl Cluster {
    pub fn start(tag: &str) -> Cluster {
        let dir = std::env::temp_dir().join(format!("rtm-slurm-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for sub in ["state", "spool"] {
            std::fs::create_dir_all(dir.join(sub)).expect("cluster folders");
        }
        let mut key = vec![0u8; 1024];
        {
            use std::io::Read;
            std::fs::File::open("/dev/urandom").and_then(|mut f| f.read_exact(&mut key)).expect("random munge key");
        }
        let key_file = dir.join("munge.key");
        std::fs::write(&key_file, &key).expect("munge key");
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&key_file, std::fs::Permissions::from_mode(0o600)).expect("key permissions");

        let host = output("hostname", &["-s"]);
        let user = output("id", &["-un"]);
        let socket = dir.join("munge.socket");
        let d = dir.display();
        let conf = dir.join("slurm.conf");
        std::fs::write(
            &conf,
            format!(
                "ClusterName=rtmtest\nSlurmctldHost={host}\nSlurmUser={user}\nSlurmdUser={user}\nAuthType=auth/munge\nAuthInfo=socket={socket}\nCredType=cred/munge\nMpiDefault=none\nProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\nReturnToService=2\nSlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\nSlurmdSpoolDir={d}/spool\nStateSaveLocation={d}/state\nSlurmctldPort={ctld}\nSlurmdPort={slurmd}\nSlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\nJobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\nJobCompType=jobcomp/none\nMinJobAge=3600\nKillWait=5\nSlurmdParameters=config_overrides\nNodeName={host} CPUs=2 State=UNKNOWN\nPartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
                socket = socket.display(),
                ctld = free_port(),
                slurmd = free_port(),
            ),
        )
        .expect("slurm.conf");
        let mut cluster = Cluster { dir: dir.clone(), conf: conf.clone(), daemons: Vec::new() };
        let spawn = |program: &'static str, args: Vec<String>, log: &str| -> (&'static str, Child) {
            let log = std::fs::File::create(dir.join(log)).expect("daemon log");
            let child = Command::new(program)
                .args(args)
                .env("SLURM_CONF", &conf)
                .stdin(Stdio::null())
                .stdout(log.try_clone().expect("log"))
                .stderr(log)
                .spawn()
                .unwrap_or_else(|e| panic!("start {program}: {e}"));
            (program, child)
        };
        let f = |name: &str| format!("{}", dir.join(name).display());
        cluster.daemons.push(spawn(
            DAEMONS[0],
            vec![
                "-F".into(),
                "--force".into(),
                format!("--key-file={}", key_file.display()),
                format!("--socket={}", socket.display()),
                format!("--pid-file={}", f("munged.pid")),
                format!("--log-file={}", f("munged.log")),
                format!("--seed-file={}", f("munged.seed")),
            ],
            "munged.out",
        ));
        assert!(
            wait_for(Duration::from_secs(10), || socket.exists()),
            "munged did not start: {}",
            cluster.log("munged.out")
        );
        let conf_arg = conf.display().to_string();
        cluster.daemons.push(spawn(DAEMONS[1], vec!["-D".into(), "-f".into(), conf_arg.clone()], "slurmctld.out"));
        cluster.daemons.push(spawn(DAEMONS[2], vec!["-D".into(), "-f".into(), conf_arg], "slurmd.out"));
        let idle = wait_for(Duration::from_secs(60), || {
            let out = Command::new("sinfo").args(["--noheader", "--format=%T"]).env("SLURM_CONF", &conf).output();
            out.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        });
        assert!(idle, "the node never became idle:\n{}\n{}", cluster.log("slurmctld.log"), cluster.log("slurmd.log"));
        cluster
    }

    /// The end of one of the cluster's logs, for failure messages.
    pub fn log(&self, name: &str) -> String {
        let text = std::fs::read_to_string(self.dir.join(name)).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(20)..].join("\n")
    }

    /// Runs a Slurm client command against this cluster.
    pub fn client(&self, program: &str, args: &[&str]) -> std::process::Output {
        Command::new(program)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .output()
            .unwrap_or_else(|e| panic!("{program}: {e}"))
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // jobs left by a failed test must not outlive the cluster
        let jobs = String::from_utf8_lossy(&self.client("squeue", &["--noheader", "--format=%A"]).stdout).into_owned();
        for job in jobs.split_whitespace() {
            let _ = self.client("scancel", &[job]);
        }
        wait_for(Duration::from_secs(20), || {
            String::from_utf8_lossy(&self.client("squeue", &["--noheader"]).stdout).trim().is_empty()
        });
        // slurmd, slurmctld, then munged: by their pids, SIGTERM, then SIGKILL after 10 s
        for (name, child) in self.daemons.iter_mut().rev() {
            let _ = Command::new("kill").args(["-TERM", &child.id().to_string()]).status();
            if !wait_for(Duration::from_secs(10), || child.try_wait().is_ok_and(|s| s.is_some())) {
                eprintln!("{name} did not stop on SIGTERM; killing it");
                let _ = child.kill();
                let _ = child.wait();
            }
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}
