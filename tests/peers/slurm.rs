//! A sharded report on a real Slurm: a one-node cluster on this machine (munged, slurmctld and
//! slurmd started by the test with a configuration it writes, stopped by PID at the end), the
//! report and a robustness map each submitted through `scripts/slurm/submit.sh` as four array
//! tasks and a dependent merge job, and the merged outputs compared with the unsharded ones byte
//! for byte. It needs Slurm (`apt-get install slurm-wlm munge`).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use super::common;

use common::peers::find_program as find;

/// The daemons of a one-node cluster, stopped (SIGTERM, then waited for) when dropped.
struct Cluster {
    dir: PathBuf,
    children: Vec<(&'static str, Child)>,
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        let host =
            String::from_utf8(Command::new("hostname").arg("-s").output().unwrap().stdout).unwrap().trim().to_string();
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let d = dir.display();
        for sub in ["state", "spool"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        let conf = format!(
            "ClusterName=qfitest\nSlurmctldHost={host}\nSlurmctldPort=16817\nSlurmdPort=16818\n\
             AuthType=auth/munge\nAuthInfo=socket={d}/munge.sock\nCredType=cred/munge\n\
             SlurmUser=root\nSlurmdUser=root\nStateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\n\
             SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
             SlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\n\
             ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSchedulerType=sched/backfill\n\
             SelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\nMpiDefault=none\nReturnToService=2\n\
             AccountingStorageType=accounting_storage/none\nJobCompType=jobcomp/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             NodeName={host} CPUs={cpus} State=UNKNOWN\nPartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n"
        );
        std::fs::write(dir.join("slurm.conf"), conf).unwrap();
        let mut cluster = Cluster { dir: dir.to_path_buf(), children: Vec::new() };
        let spawn = |name: &'static str, args: Vec<String>| -> (&'static str, Child) {
            let log = std::fs::File::create(dir.join(format!("{name}.stderr"))).unwrap();
            let child = Command::new(find(name).unwrap())
                .args(args)
                .env("SLURM_CONF", dir.join("slurm.conf"))
                .stdout(Stdio::null())
                .stderr(log)
                .spawn()
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            (name, child)
        };
        cluster.children.push(spawn(
            "munged",
            [
                "-F",
                "--force",
                &format!("--socket={d}/munge.sock"),
                "--key-file=/etc/munge/munge.key",
                &format!("--pid-file={d}/munged.pid"),
                &format!("--log-file={d}/munged.log"),
                &format!("--seed-file={d}/munge.seed"),
            ]
            .map(String::from)
            .to_vec(),
        ));
        cluster.wait_for(|| dir.join("munge.sock").exists(), "munged's socket");
        let conf = dir.join("slurm.conf").display().to_string();
        cluster.children.push(spawn("slurmctld", vec!["-D".into(), "-f".into(), conf.clone()]));
        cluster.children.push(spawn("slurmd", vec!["-D".into(), "-f".into(), conf]));
        cluster.wait_for(
            || {
                cluster_cmd(dir, "sinfo", &["--noheader", "--format=%t"])
                    .is_some_and(|s| s.trim() == "idle" || s.trim() == "mix")
            },
            "the node to be idle",
        );
        cluster
    }

    fn wait_for(&self, ready: impl Fn() -> bool, what: &str) {
        let start = Instant::now();
        while !ready() {
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "Slurm: waited a minute for {what}; logs in {}",
                self.dir.display()
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // In reverse order of start, each by its PID.
        for (_, child) in self.children.iter_mut().rev() {
            unsafe {
                libc::kill(child.id() as i32, libc::SIGTERM);
            }
            let start = Instant::now();
            while child.try_wait().ok().flatten().is_none() {
                if start.elapsed() > Duration::from_secs(10) {
                    let _ = child.kill();
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }
}

/// Runs a Slurm client command against the test's cluster; its stdout when it succeeded.
fn cluster_cmd(dir: &Path, program: &str, args: &[&str]) -> Option<String> {
    let o = Command::new(find(program)?).args(args).env("SLURM_CONF", dir.join("slurm.conf")).output().ok()?;
    o.status.success().then(|| String::from_utf8_lossy(&o.stdout).into_owned())
}

/// Needs Slurm.
pub fn a_report_and_a_map_sharded_on_a_real_slurm_equal_the_unsharded_ones() {
    let dir = std::env::temp_dir().join(format!("qfi-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cluster = Cluster::start(&dir);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let work = [
        "report",
        "--situations",
        "S1,S3",
        "--controllers",
        "pid:kb/cartpole/pid-s1.json",
        "fc:kb/cartpole/kb1.json",
        "--reference",
        "pid:kb/cartpole/pid-s1s2.json",
        "--seeds",
        "40",
    ];
    let out = dir.join("report");
    let o = Command::new(root.join("scripts/slurm/submit.sh"))
        .args(["--out", out.to_str().unwrap(), "--shards", "4", "--qfi", env!("CARGO_BIN_EXE_qfi"), "--wait", "--"])
        .args(work)
        .current_dir(root)
        .env("SLURM_CONF", dir.join("slurm.conf"))
        .output()
        .unwrap();
    let said = format!("{}{}", common::stdout(&o), common::stderr(&o));
    assert!(o.status.success(), "submit.sh: {said}\nlogs in {}", dir.display());
    assert!(said.contains("array job") && said.contains("merge job"), "{said}");
    for k in 0..4 {
        assert!(out.join(format!("part-{k}.json")).is_file(), "part {k}: {said}");
    }
    let md = common::stdout(&common::qfi(&work));
    let json = common::stdout(&common::qfi(&[&work[..], &["--json"]].concat()));
    assert_eq!(std::fs::read_to_string(out.join("report.md")).unwrap(), md);
    assert_eq!(std::fs::read_to_string(out.join("report.json")).unwrap(), json);

    // And a four-share robustness map, with its heat maps.
    let map = [
        "map",
        "--situation",
        "S3",
        "--controller",
        "pid:kb/cartpole/pid-s1.json",
        "--controller",
        "fc:kb/cartpole/kb1.json",
        "--x",
        "delay=0:0.03:0.01",
        "--y",
        "sensor_noise=0:0.02:0.01",
        "--seeds",
        "10",
    ];
    let out = dir.join("map");
    let o = Command::new(root.join("scripts/slurm/submit.sh"))
        .args(["--out", out.to_str().unwrap(), "--shards", "4", "--qfi", env!("CARGO_BIN_EXE_qfi"), "--wait", "--"])
        .args(map)
        .current_dir(root)
        .env("SLURM_CONF", dir.join("slurm.conf"))
        .output()
        .unwrap();
    let said = format!("{}{}", common::stdout(&o), common::stderr(&o));
    assert!(o.status.success(), "submit.sh map: {said}\nlogs in {}", dir.display());
    assert_eq!(std::fs::read_to_string(out.join("map.md")).unwrap(), common::stdout(&common::qfi(&map)));
    let json = common::stdout(&common::qfi(&[&map[..], &["--json"]].concat()));
    assert_eq!(std::fs::read_to_string(out.join("map.json")).unwrap(), json);
    assert!(std::fs::read(out.join("map.png")).unwrap().starts_with(b"\x89PNG"));
    drop(cluster);
    let _ = std::fs::remove_dir_all(&dir);
}
