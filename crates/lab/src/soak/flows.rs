//! The soak's default scenario.

/// Two flows of `robots` robots (half up, half down, on lanes 0.5 m apart)
/// through a row of obstacles 5 m long: every leg meets the other flow.
pub fn scenario(robots: u32) -> String {
    let mut s = format!(
        "# Written by `fleet soak`: {robots} robots in two opposing flows, shuttling.\n\
         name = \"flows-{robots}\"\nseed = 1\n[world]\ndt = 1.0\nmax_ticks = 100\n\
         goal_tolerance = 0.1\nkinematics = \"unicycle\"\nshuttle = true\n\
         [planner]\nweights = [0.4, 0.3, 0.3]\nrobot_safety = 0.25\nstep_radius = 0.146\n"
    );
    for i in 0..robots {
        let x = f64::from(i / 2) + 0.5 * f64::from(i % 2);
        let (from, to, heading) = if i % 2 == 0 {
            (0.0, 5.0, std::f64::consts::FRAC_PI_2)
        } else {
            (5.0, 0.0, -std::f64::consts::FRAC_PI_2)
        };
        s += &format!(
            "[[robots]]\nstart = [{x}, {from}]\ngoal = [{x}, {to}]\nheading = {heading}\n"
        );
    }
    // An obstacle in every third upward lane, as in crowd-20.
    for lane in (2..robots.div_ceil(2)).step_by(3) {
        s += &format!("[[obstacles]]\ncenter = [{lane}.0, 2.5]\nradius = 0.15\nsafety = 0.3\n");
    }
    s
}
