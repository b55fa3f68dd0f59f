//! Shards of a study for a job array: one slice of the design per machine, and the record
//! (shard.json) each shard's folder keeps of itself.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::analysis::{SampleRow, SampleStatus};
use crate::error::Result;
use crate::io::stamp::{Layout, Stamp};
use crate::io::write_json;

/// A slice of a study's samples for one machine of a job array: shard `index` of `count`
/// (1-based, as `K/N` on the command line) computes the samples
/// ⌊total (K − 1) / N⌋ … ⌊total K / N⌋ − 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Shard {
    /// This shard, 1 to `count`.
    pub index: usize,
    /// How many shards the study is split into.
    pub count: usize,
}

impl Shard {
    /// The sample indices of this shard in a design of `total` samples.
    pub fn range(&self, total: usize) -> std::ops::Range<usize> {
        let at = |k: usize| (total as u128 * k as u128 / self.count as u128) as usize;
        at(self.index - 1)..at(self.index)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Shard, String> {
        let parsed = s
            .split_once('/')
            .and_then(|(k, n)| Some((k.trim().parse::<usize>().ok()?, n.trim().parse::<usize>().ok()?)));
        let not_a_shard = || format!("`{s}` is not K/N with 1 <= K <= N <= {MAX_SHARDS} (shard K of N)");
        let (index, count) = parsed.ok_or_else(not_a_shard)?;
        Shard::new(index, count).map_err(|_| not_a_shard())
    }
}

impl Shard {
    /// Shard `index` of `count`, or why there is no such shard.
    pub fn new(index: usize, count: usize) -> std::result::Result<Shard, String> {
        if (1..=count).contains(&index) && count <= MAX_SHARDS {
            Ok(Shard { index, count })
        } else {
            Err(format!("shard {index} of {count}: need 1 <= k <= n <= {MAX_SHARDS}"))
        }
    }
}

/// Most shards a study may be split into.
pub(crate) const MAX_SHARDS: usize = 100_000;

/// The layout of shard.json.
pub const SHARD_LAYOUT: Layout = Layout { name: "shard", version: 2 };

/// What a shard's folder says of itself (shard.json).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ShardSummary {
    /// Its layout ([`SHARD_LAYOUT`]) and the talus that wrote it.
    #[serde(flatten)]
    pub stamp: Stamp,
    /// The shard.
    pub shard: Shard,
    /// Its first sample index.
    pub first: usize,
    /// One past its last sample index.
    pub end: usize,
    /// Samples in the whole design.
    pub total: usize,
    /// Samples with no output from a failure.
    pub failed: usize,
    /// Samples with some outputs missing.
    pub partial: usize,
    /// Samples whose perturbed atlas was refused by the atlas format's rules.
    #[serde(default)]
    pub refused: usize,
}

/// The shard file of a shard's folder.
pub(crate) const SHARD_FILE: &str = "shard.json";

/// Writes a shard's shard.json: its slice of a design of `total` samples, and what its rows say.
pub(super) fn write_shard(out: &Path, shard: Shard, total: usize, rows: &[SampleRow]) -> Result<ShardSummary> {
    let range = shard.range(total);
    let count = |status: SampleStatus| rows.iter().filter(|r| r.status == status).count();
    let summary = ShardSummary {
        stamp: SHARD_LAYOUT.stamp(),
        shard,
        first: range.start,
        end: range.end,
        total,
        failed: count(SampleStatus::Failed),
        partial: count(SampleStatus::Partial),
        refused: count(SampleStatus::Refused),
    };
    write_json(&out.join(SHARD_FILE), &summary)?;
    Ok(summary)
}
