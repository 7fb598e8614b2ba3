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

    #[test]
    fn is_a_pure_function() {
        assert_eq!(step_seed(7, 3, 11), step_seed(7, 3, 11));
    }
}
