//! Degree helpers. Angles in alight carry their unit in the name (`_deg`, `_rad`).

/// Wraps an angle in degrees to (-180, 180].
pub fn wrap_deg(angle_deg: f64) -> f64 {
    let mut a = angle_deg % 360.0;
    if a <= -180.0 {
        a += 360.0;
    } else if a > 180.0 {
        a -= 360.0;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::wrap_deg;

    #[test]
    fn wraps_into_half_open_interval() {
        for (input, expected) in [
            (0.0, 0.0),
            (180.0, 180.0),
            (-180.0, 180.0),
            (190.0, -170.0),
            (-190.0, 170.0),
            (540.0, 180.0),
            (-721.0, -1.0),
            (359.5, -0.5),
        ] {
            assert!(
                (wrap_deg(input) - expected).abs() < 1e-9,
                "{input} -> {}",
                wrap_deg(input)
            );
        }
    }
}
