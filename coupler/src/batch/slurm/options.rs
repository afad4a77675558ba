//! What a member asks of Slurm: partition, time limit, cores, account and any other sbatch
//! argument, from the command line over the sweep or study file's `[slurm]` table.

use serde::{Deserialize, Serialize};

/// Cores per member when nobody says: the coupler and one solver process each (docs/sweep-and-study.md).
pub const DEFAULT_CPUS_PER_MEMBER: u32 = 2;

/// The `[slurm]` table of a sweep or study file, and the command line's `--partition` etc.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlurmOptions {
    /// `sbatch --partition`; the cluster's default partition when absent.
    #[serde(default)]
    pub partition: Option<String>,
    /// `sbatch --time` of each member (`MM`, `HH:MM:SS`, `D-HH`, ...); the partition's default when absent.
    #[serde(default)]
    pub time: Option<String>,
    /// `sbatch --cpus-per-task` of each member, at least 1.
    #[serde(default)]
    pub cpus_per_member: Option<u32>,
    /// `sbatch --account`.
    #[serde(default)]
    pub account: Option<String>,
    /// Further sbatch arguments, passed as they are (`--qos=short`, `--mem=4G`, ...).
    #[serde(default)]
    pub sbatch_args: Vec<String>,
}

impl SlurmOptions {
    /// These options (the command line's) over `file`'s: a value given here wins; the extra
    /// arguments are the file's then these.
    pub fn over(&self, file: &SlurmOptions) -> SlurmOptions {
        SlurmOptions {
            partition: self.partition.clone().or_else(|| file.partition.clone()),
            time: self.time.clone().or_else(|| file.time.clone()),
            cpus_per_member: self.cpus_per_member.or(file.cpus_per_member),
            account: self.account.clone().or_else(|| file.account.clone()),
            sbatch_args: file.sbatch_args.iter().chain(&self.sbatch_args).cloned().collect(),
        }
    }

    pub fn cpus(&self) -> u32 {
        self.cpus_per_member.unwrap_or(DEFAULT_CPUS_PER_MEMBER)
    }

    /// The sbatch arguments these options stand for (before the job's own: array, output, ...).
    pub fn sbatch_args(&self) -> Vec<String> {
        let mut args = vec![format!("--cpus-per-task={}", self.cpus())];
        if let Some(p) = &self.partition {
            args.push(format!("--partition={p}"));
        }
        if let Some(t) = &self.time {
            args.push(format!("--time={t}"));
        }
        if let Some(a) = &self.account {
            args.push(format!("--account={a}"));
        }
        args.extend(self.sbatch_args.iter().cloned());
        args
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_command_line_wins_and_extra_arguments_add_up() {
        let file: SlurmOptions =
            toml::from_str("partition = \"long\"\ntime = \"2:00:00\"\nsbatch_args = [\"--qos=low\"]")
                .expect("slurm table");
        let cli = SlurmOptions {
            partition: Some("short".into()),
            cpus_per_member: Some(4),
            sbatch_args: vec!["--mem=2G".into()],
            ..Default::default()
        };
        let merged = cli.over(&file);
        assert_eq!(
            merged.sbatch_args(),
            ["--cpus-per-task=4", "--partition=short", "--time=2:00:00", "--qos=low", "--mem=2G"]
        );
        assert_eq!(SlurmOptions::default().sbatch_args(), ["--cpus-per-task=2"]);
        let err = toml::from_str::<SlurmOptions>("queue = \"x\"").expect_err("unknown key");
        assert!(err.to_string().contains("queue"), "{err}");
    }
}
