//! Seed derivation. A planner's random stream depends only on
//! (scenario seed, robot id, tick), never on scheduling, so a restarted
//! planner produces exactly what the original would have.

/// SplitMix64 finaliser: a cheap bijective mixer with good avalanche.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The seed of one robot's planning step at one tick.
pub fn step_seed(scenario_seed: u64, robot: u32, tick: u64) -> u64 {
    let a = mix(scenario_seed ^ 0x9e37_79b9_7f4a_7c15);
    let b = mix(a ^ u64::from(robot).wrapping_mul(0xd1b5_4a32_d192_ed03));
    mix(b ^ tick.wrapping_mul(0xabc9_8388_fb8b_ac03))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distinct_inputs_give_distinct_seeds() {
        let mut seen = std::collections::HashSet::new();
        for seed in 0..4 {
            for robot in 0..16 {
                for tick in 0..64 {
                    assert!(seen.insert(step_seed(seed, robot, tick)));
                }
            }
        }
    }

    /// The derivation is pinned: these values were computed once from
    /// the current mixer and written down. Any change to it changes every
    /// seeded run (recorded trajectories, the determinism tests' baselines),
    /// so it must be a deliberate change of this table too.
    #[test]
    fn derivation_is_pinned_to_known_values() {
        let known: [((u64, u32, u64), u64); 5] = [
            ((0, 0, 0), 0x33fe_8bd4_f9c5_7863),
            ((7, 3, 11), 0x0157_ae6f_245c_d3a4),
            ((42, 0, 1), 0x3f7f_0627_a5a9_c991),
            ((42, 1, 0), 0x74dc_7851_ea78_d0fd),
            ((u64::MAX, 1023, 1 << 40), 0x3d10_2f5a_6587_1a50),
        ];
        for ((seed, robot, tick), want) in known {
            assert_eq!(
                step_seed(seed, robot, tick),
                want,
                "step_seed({seed}, {robot}, {tick})"
            );
        }
    }
}
