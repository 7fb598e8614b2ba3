//! How far each part of a decision can see. A planner reads only the
//! bodies the world's grids list near it (see `decide`), so every module
//! that reads other bodies says how far from the robot a centre can lie
//! and still change what the module does, given the largest sizes and
//! speeds in the snapshot (its [`Extents`]). Each module's tests hold its
//! sight sharp: a body just inside, placed at worst, counts; one just
//! beyond never does.

pub use shared::world_state::Extents;

/// How far from a robot another robot's centre, and an obstacle's, can
/// lie and still matter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sight {
    pub robots: f64,
    pub obstacles: f64,
}

impl Sight {
    /// As far as either sees, kind by kind: infinite (every body) where
    /// either is not a number, since a reach that cannot be computed
    /// bounds nothing.
    pub fn or(self, other: Sight) -> Sight {
        let wider = |a: f64, b: f64| {
            if a.is_nan() || b.is_nan() {
                f64::INFINITY
            } else {
                a.max(b)
            }
        };
        Sight {
            robots: wider(self.robots, other.robots),
            obstacles: wider(self.obstacles, other.obstacles),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wider_sight_wins_and_nan_sees_everything() {
        let a = Sight {
            robots: 1.0,
            obstacles: 3.0,
        };
        let b = Sight {
            robots: 2.0,
            obstacles: f64::NAN,
        };
        let both = a.or(b);
        assert_eq!((both.robots, both.obstacles), (2.0, f64::INFINITY));
        assert_eq!(b.or(a).robots, 2.0);
    }
}
