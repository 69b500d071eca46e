//! Sharding a batch: `--shard I/N` assigns captures by a hash of their id, so shards are
//! disjoint, complete and stable; `--shard auto` takes I and N from the scheduler (a Slurm
//! array task or a Kubernetes indexed Job). Also the input-set fingerprint that
//! `merge-results` compares across shards.

use crate::numeric::Fnv64;

/// The `--shard` value: an explicit `I/N`, or `auto` (from the scheduler's environment).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShardArg {
    Fixed(usize, usize),
    Auto,
}

/// Parses `I/N` (0 ≤ I < N) or `auto`.
pub fn parse_shard(s: &str) -> Result<ShardArg, String> {
    if s.trim() == "auto" {
        return Ok(ShardArg::Auto);
    }
    let (i, n) = s.split_once('/').ok_or_else(|| format!("`{s}`: expected I/N, e.g. 0/4, or `auto`"))?;
    let (i, n): (usize, usize) = (i.trim().parse().map_err(|_| format!("`{i}` is not a shard index"))?, n.trim().parse().map_err(|_| format!("`{n}` is not a shard count"))?);
    if n == 0 || i >= n {
        return Err(format!("shard {i}/{n}: expected 0 ≤ I < N"));
    }
    Ok(ShardArg::Fixed(i, n))
}

/// Resolves `--shard` to `(I, N)`. `auto` reads, in order: Slurm's `SLURM_ARRAY_TASK_ID` and
/// `SLURM_ARRAY_TASK_COUNT` (index relative to `SLURM_ARRAY_TASK_MIN`; the array must have
/// step 1), then Kubernetes' `JOB_COMPLETION_INDEX` (indexed Job) with the count from
/// `--shard-count` or `LUXCHECK_SHARD_COUNT`. Neither set is an error naming them.
pub fn resolve_shard(arg: Option<ShardArg>, count_flag: Option<usize>, env: &dyn Fn(&str) -> Option<String>) -> anyhow::Result<Option<(usize, usize)>> {
    let num = |name: &str| -> anyhow::Result<Option<usize>> {
        match env(name) {
            None => Ok(None),
            Some(v) => v.trim().parse().map(Some).map_err(|_| anyhow::anyhow!("--shard auto: ${name} is `{v}`: expected a non-negative integer")),
        }
    };
    let (i, n, source) = match arg {
        None => return Ok(None),
        Some(ShardArg::Fixed(i, n)) => return Ok(Some((i, n))),
        Some(ShardArg::Auto) => {
            if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
                let n = num("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| anyhow::anyhow!("--shard auto: $SLURM_ARRAY_TASK_ID is set but $SLURM_ARRAY_TASK_COUNT is not"))?;
                if let Some(step) = num("SLURM_ARRAY_TASK_STEP")? {
                    anyhow::ensure!(step == 1, "--shard auto: the Slurm array has step {step}: use --array=0-{} (step 1) so task ids are shard indices", n.saturating_sub(1));
                }
                let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
                anyhow::ensure!(id >= min, "--shard auto: $SLURM_ARRAY_TASK_ID {id} is below $SLURM_ARRAY_TASK_MIN {min}");
                (id - min, n, "SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT")
            } else if let Some(idx) = num("JOB_COMPLETION_INDEX")? {
                let n = match count_flag {
                    Some(n) => n,
                    None => num("LUXCHECK_SHARD_COUNT")?.ok_or_else(|| anyhow::anyhow!("--shard auto: $JOB_COMPLETION_INDEX is set; give the shard count (the Job's completions) with --shard-count N or $LUXCHECK_SHARD_COUNT"))?,
                };
                (idx, n, "JOB_COMPLETION_INDEX")
            } else {
                anyhow::bail!("--shard auto: neither Slurm ($SLURM_ARRAY_TASK_ID, $SLURM_ARRAY_TASK_COUNT) nor a Kubernetes indexed Job ($JOB_COMPLETION_INDEX) is in the environment: run inside an array job or give --shard I/N")
            }
        }
    };
    anyhow::ensure!(n > 0 && i < n, "--shard auto: shard {i}/{n} from {source}: expected 0 ≤ I < N");
    Ok(Some((i, n)))
}

/// Fingerprint of a run's whole input set before sharding: FNV-1a 64 over the sorted capture
/// keys and manifest hashes. Shards of one input set carry the same value, which
/// `merge-results` compares.
pub fn input_set_hash(mut keys: Vec<(String, String, String)>) -> String {
    keys.sort();
    let mut h = Fnv64::new();
    for (id, manifest, hash) in &keys {
        for part in [id, manifest, hash] {
            h.write(part.as_bytes());
            h.write(&[0]);
        }
    }
    format!("{:016x}", h.finish())
}
#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
    }

    #[test]
    fn shard_five_of_four_is_refused() {
        assert!(parse_shard("5/4").unwrap_err().contains("expected 0 ≤ I < N"));
        assert!(parse_shard("4/4").is_err());
        assert!(parse_shard("0/0").is_err());
        assert_eq!(parse_shard("3/4"), Ok(ShardArg::Fixed(3, 4)));
        assert_eq!(parse_shard("auto"), Ok(ShardArg::Auto));
    }

    #[test]
    fn shard_auto_reads_slurm_array_relative_to_its_min() {
        let e = env(&[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_ARRAY_TASK_MIN", "0")]);
        assert_eq!(resolve_shard(Some(ShardArg::Auto), None, &e).unwrap(), Some((3, 4)));
        let e = env(&[("SLURM_ARRAY_TASK_ID", "4"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_ARRAY_TASK_MIN", "1")]);
        assert_eq!(resolve_shard(Some(ShardArg::Auto), None, &e).unwrap(), Some((3, 4)));
        let e = env(&[("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_COUNT", "2"), ("SLURM_ARRAY_TASK_STEP", "2")]);
        assert!(resolve_shard(Some(ShardArg::Auto), None, &e).unwrap_err().to_string().contains("step 2"));
    }

    #[test]
    fn shard_auto_reads_kubernetes_index_with_count_from_flag_or_variable() {
        let e = env(&[("JOB_COMPLETION_INDEX", "1")]);
        assert_eq!(resolve_shard(Some(ShardArg::Auto), Some(3), &e).unwrap(), Some((1, 3)));
        assert!(resolve_shard(Some(ShardArg::Auto), None, &e).unwrap_err().to_string().contains("--shard-count"));
        let e = env(&[("JOB_COMPLETION_INDEX", "1"), ("LUXCHECK_SHARD_COUNT", "2")]);
        assert_eq!(resolve_shard(Some(ShardArg::Auto), None, &e).unwrap(), Some((1, 2)));
        let e = env(&[("JOB_COMPLETION_INDEX", "2"), ("LUXCHECK_SHARD_COUNT", "2")]);
        assert!(resolve_shard(Some(ShardArg::Auto), None, &e).is_err(), "index must be below the count");
    }

    #[test]
    fn shard_auto_without_scheduler_environment_is_an_error_naming_the_variables() {
        let err = resolve_shard(Some(ShardArg::Auto), None, &env(&[])).unwrap_err().to_string();
        assert!(err.contains("SLURM_ARRAY_TASK_ID") && err.contains("JOB_COMPLETION_INDEX"), "{err}");
    }
}

