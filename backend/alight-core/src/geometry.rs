//! Direction to the pad and pixel size (SPEC §3-4, paper eqs. 1-4).
//!
//! Conventions (SPEC §3): image `u` right, `v` down. `phi_u` is positive when the pad is right of
//! the image centre, `theta_v` positive when it is above the centre (farther from nadir). The
//! gimbal's `phi_g` is its yaw relative to the aircraft heading (clockwise positive) and
//! `theta_g` its axis angle from straight down.
//!
//! Two deliberate refinements of the paper's formulas, both agreeing with them near the image
//! centre and away from nadir:
//! - pixel offsets use the exact pinhole form per axis, `phi_u = atan(x / f_x)`,
//!   `theta_v = atan(-y / f_y)` (with the pixel undistorted first when a calibration is
//!   configured), rather than the linear `offset * FOV`, which is off by over a degree near the
//!   edge of the wide lens;
//! - `phi` and `theta` come from rotating the camera ray through the gimbal angles into the
//!   aircraft's level frame, rather than the small-angle sums `phi_g + phi_u`,
//!   `theta_g + theta_v`. The sums break near nadir, where a pad just right of the image centre
//!   has bearing 90 deg, not `phi_g`; the rotation has no such singularity.

use crate::angle::wrap_deg;
use crate::camera::SensorModel;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The gimbal's pointing relative to the aircraft: `phi_g` and `theta_g` of SPEC §3.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GimbalAngles {
    /// Yaw relative to the aircraft heading, degrees, positive clockwise (`phi_g`).
    pub phi_g_deg: f64,
    /// Camera axis angle from straight down, degrees: 0 = nadir, 90 = horizon (`theta_g`).
    pub theta_g_deg: f64,
}

impl GimbalAngles {
    /// Straight down with the yaw centred.
    pub const DOWN: GimbalAngles = GimbalAngles {
        phi_g_deg: 0.0,
        theta_g_deg: 0.0,
    };

    /// From DJI's convention (pitch -90 = straight down, yaw relative to the aircraft).
    pub fn from_dji(pitch_deg: f64, yaw_relative_deg: f64) -> Self {
        GimbalAngles {
            phi_g_deg: wrap_deg(yaw_relative_deg),
            theta_g_deg: 90.0 + pitch_deg,
        }
    }

    /// DJI pitch (-90 = straight down).
    pub fn dji_pitch_deg(&self) -> f64 {
        self.theta_g_deg - 90.0
    }
}

/// The pad's angular offset from the image centre, degrees.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct OffsetAngles {
    pub phi_u_deg: f64,
    pub theta_v_deg: f64,
}

/// Angular offset of pixel `(u, v)` from the optical axis, exact pinhole form.
pub fn offset_angles(model: &SensorModel, zoom: f64, u: f64, v: f64) -> OffsetAngles {
    let (x, y) = normalized(model, zoom, u, v);
    OffsetAngles {
        phi_u_deg: x.atan().to_degrees(),
        theta_v_deg: (-y).atan().to_degrees(),
    }
}

/// The paper's linear mapping, `phi_u = (u - u_c) / (2 u_c) * FOV_u`,
/// `theta_v = (v_c - v) / (2 v_c) * FOV_v`. Kept for comparison and tests.
pub fn offset_angles_linear(model: &SensorModel, zoom: f64, u: f64, v: f64) -> OffsetAngles {
    let (fov_u, fov_v) = model.fov_deg(zoom);
    let uc = f64::from(model.width_px) / 2.0;
    let vc = f64::from(model.height_px) / 2.0;
    OffsetAngles {
        phi_u_deg: (u - uc) / (2.0 * uc) * fov_u,
        theta_v_deg: (vc - v) / (2.0 * vc) * fov_v,
    }
}

/// The pixel where a ray at `offset` from the optical axis lands (inverse of
/// [`offset_angles`], distortion included when calibrated).
pub fn pixel_of_offset(model: &SensorModel, zoom: f64, offset: OffsetAngles) -> (f64, f64) {
    let (fx, fy, cx, cy) = model.intrinsics_px(zoom);
    let x = offset.phi_u_deg.to_radians().tan();
    let y = -offset.theta_v_deg.to_radians().tan();
    let (xd, yd) = match model.calibration(zoom) {
        Some(c) => distort(c.distortion, x, y),
        None => (x, y),
    };
    (cx + fx * xd, cy + fy * yd)
}

/// Normalized (undistorted) image coordinates `(x, y)` of pixel `(u, v)`: `x` right, `y` down.
fn normalized(model: &SensorModel, zoom: f64, u: f64, v: f64) -> (f64, f64) {
    let (fx, fy, cx, cy) = model.intrinsics_px(zoom);
    let (xd, yd) = ((u - cx) / fx, (v - cy) / fy);
    match model.calibration(zoom) {
        Some(c) => undistort(c.distortion, xd, yd),
        None => (xd, yd),
    }
}

fn distort(d: [f64; 5], x: f64, y: f64) -> (f64, f64) {
    let [k1, k2, p1, p2, k3] = d;
    let r2 = x * x + y * y;
    let radial = 1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
    (
        x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
        y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
    )
}

/// Fixed-point inversion of [`distort`] (as OpenCV's `undistortPoints` does).
fn undistort(d: [f64; 5], xd: f64, yd: f64) -> (f64, f64) {
    let (mut x, mut y) = (xd, yd);
    for _ in 0..20 {
        let (xe, ye) = distort(d, x, y);
        x -= xe - xd;
        y -= ye - yd;
    }
    (x, y)
}

/// The camera's optical axis, image right and image up in the aircraft's level frame (x forward,
/// y right, z down), for the gimbal pointing `gimbal`.
fn camera_basis(gimbal: GimbalAngles) -> [Vector3<f64>; 3] {
    let (sp, cp) = gimbal.phi_g_deg.to_radians().sin_cos();
    let (st, ct) = gimbal.theta_g_deg.to_radians().sin_cos();
    [
        Vector3::new(st * cp, st * sp, ct),
        Vector3::new(-sp, cp, 0.0),
        Vector3::new(ct * cp, ct * sp, -st),
    ]
}

/// Unit ray toward an image offset, in the aircraft's level frame: x forward, y right, z down.
pub fn ray_level_frame(gimbal: GimbalAngles, offset: OffsetAngles) -> Vector3<f64> {
    let [axis, right, up] = camera_basis(gimbal);
    let ray = axis
        + right * offset.phi_u_deg.to_radians().tan()
        + up * offset.theta_v_deg.to_radians().tan();
    ray.normalize()
}

/// The offset from the optical axis at which the camera, pointed by `gimbal`, sees a level-frame
/// ray (the inverse of [`ray_level_frame`]); `None` when the ray is not in front of the camera.
pub fn offset_of_ray(gimbal: GimbalAngles, ray: &Vector3<f64>) -> Option<OffsetAngles> {
    let [axis, right, up] = camera_basis(gimbal);
    let depth = ray.dot(&axis);
    // NaN (a non-finite ray) is not in front either.
    if depth.is_nan() || depth <= 1e-9 {
        return None;
    }
    Some(OffsetAngles {
        phi_u_deg: (ray.dot(&right) / depth).atan().to_degrees(),
        theta_v_deg: (ray.dot(&up) / depth).atan().to_degrees(),
    })
}

/// A level-frame ray as the aircraft sees it after turning `heading_change_deg` clockwise: its
/// bearing from the heading falls by as much.
pub fn turn_ray(ray: &Vector3<f64>, heading_change_deg: f64) -> Vector3<f64> {
    let (s, c) = heading_change_deg.to_radians().sin_cos();
    Vector3::new(c * ray.x + s * ray.y, -s * ray.x + c * ray.y, ray.z)
}

/// The direction to the pad: `(phi, theta)` in degrees (SPEC §3; see the module doc).
pub fn direction_deg(gimbal: GimbalAngles, offset: OffsetAngles) -> (f64, f64) {
    direction_of_ray(&ray_level_frame(gimbal, offset))
}

/// `(phi, theta)` of a level-frame ray (x forward, y right, z down), degrees. Straight down
/// gives `phi = 0`.
pub fn direction_of_ray(ray: &Vector3<f64>) -> (f64, f64) {
    let horizontal = ray.x.hypot(ray.y);
    let theta = horizontal.atan2(ray.z).to_degrees();
    let phi = if horizontal < 1e-12 {
        0.0
    } else {
        wrap_deg(ray.y.atan2(ray.x).to_degrees())
    };
    (phi, theta)
}

/// Polygon area by the shoelace formula (absolute value; any winding).
pub fn shoelace_area(points: &[[f64; 2]]) -> f64 {
    let n = points.len();
    let twice: f64 = (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    twice.abs() / 2.0
}

/// `S_p`: the quadrilateral's area as a fraction of the frame's area (SPEC §4).
pub fn pixel_area_fraction(corners: &[[f64; 2]; 4], width_px: u32, height_px: u32) -> f64 {
    shoelace_area(corners) / (f64::from(width_px) * f64::from(height_px))
}

/// `S_p` as the sensor's pinhole would image the quadrilateral: its corners (pixels of the
/// model's frame) undistorted with the calibration, the area taken on the normalized image plane
/// and carried back to pixels by `fx fy`, as a fraction of the frame's area. Without a
/// calibration this is [`pixel_area_fraction`] exactly. With one, a pad keeps its `S_p` across the
/// frame at a given range: barrel distortion shrinks a pad near the frame's edge (by 20 % in the
/// corner of a wide lens with `k1 = -0.2`), and the commit condition and the wide <-> zoom switch
/// points would read it as farther away.
pub fn undistorted_area_fraction(model: &SensorModel, zoom: f64, corners: &[[f64; 2]; 4]) -> f64 {
    if !model.is_calibrated() {
        return pixel_area_fraction(corners, model.width_px, model.height_px);
    }
    let (fx, fy, _, _) = model.intrinsics_px(zoom);
    let plane = corners.map(|[u, v]| {
        let (x, y) = normalized(model, zoom, u, v);
        [x, y]
    });
    shoelace_area(&plane) * fx * fy / model.frame_area_px()
}

/// `psi` contribution of a tag: the angle of the tag's x axis in the image at the tag's
/// centre, degrees, positive clockwise in the image (`v` grows downward). `h` is row-major and
/// maps tag coordinates to pixels.
///
/// The direction is the derivative of the projection along the tag's x axis at its centre:
/// `(H00 H22 - H02 H20, H10 H22 - H12 H20)` (up to the positive factor `1 / H22²`). SPEC §3's
/// `atan2(H[1][0], H[0][0])` is its affine limit (`H20 = 0`); with any perspective term it
/// depends on where the tag is in the frame (`H02`, `H12` are its pixel position): a tag at
/// u = 900 px with `H20 / H22` of 2e-5 per tag unit reads about 1 deg off, and the same tag
/// read in a region of interest (other origin) reads another angle.
pub fn tag_x_axis_angle_deg(h: &[[f64; 3]; 3]) -> f64 {
    let du = h[0][0] * h[2][2] - h[0][2] * h[2][0];
    let dv = h[1][0] * h[2][2] - h[1][2] * h[2][0];
    dv.atan2(du).to_degrees()
}

/// Project a point through a row-major homography.
pub fn project(h: &[[f64; 3]; 3], p: [f64; 2]) -> [f64; 2] {
    let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
    [
        (h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w,
        (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::tests::h20t;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() < tol
    }

    #[test]
    fn a_ray_read_back_through_another_gimbal_pointing_is_where_that_camera_sees_it() {
        let seen_with = GimbalAngles {
            phi_g_deg: 20.0,
            theta_g_deg: 50.0,
        };
        let offset = OffsetAngles {
            phi_u_deg: 4.0,
            theta_v_deg: -3.0,
        };
        let ray = ray_level_frame(seen_with, offset);
        let back = offset_of_ray(seen_with, &ray).unwrap();
        assert!(close(back.phi_u_deg, 4.0, 1e-9) && close(back.theta_v_deg, -3.0, 1e-9));
        // A camera turned onto the ray sees it on its axis.
        let (phi, theta) = direction_of_ray(&ray);
        let onto = GimbalAngles {
            phi_g_deg: phi,
            theta_g_deg: theta,
        };
        let centred = offset_of_ray(onto, &ray).unwrap();
        assert!(close(centred.phi_u_deg, 0.0, 1e-9) && close(centred.theta_v_deg, 0.0, 1e-9));
        // Straight down, a pad ahead of the aircraft is above the image centre.
        let ahead = turn_ray(&Vector3::new(0.1, 0.0, 1.0), 0.0);
        let o = offset_of_ray(GimbalAngles::DOWN, &ahead).unwrap();
        assert!(
            close(o.theta_v_deg, 0.1f64.atan().to_degrees(), 1e-9),
            "{o:?}"
        );
        // Behind the camera: nothing to see.
        let behind = GimbalAngles {
            phi_g_deg: 180.0,
            theta_g_deg: 90.0,
        };
        assert_eq!(offset_of_ray(behind, &Vector3::new(1.0, 0.0, 0.0)), None);
    }

    #[test]
    fn turning_the_aircraft_clockwise_lowers_the_bearing_by_as_much() {
        let ray = ray_level_frame(
            GimbalAngles {
                phi_g_deg: 30.0,
                theta_g_deg: 60.0,
            },
            OffsetAngles::default(),
        );
        let (phi, theta) = direction_of_ray(&turn_ray(&ray, 12.0));
        assert!(
            close(phi, 18.0, 1e-9) && close(theta, 60.0, 1e-9),
            "{phi} {theta}"
        );
        let (phi, _) = direction_of_ray(&turn_ray(&ray, -200.0));
        assert!(close(phi, -130.0, 1e-9), "{phi}");
    }

    #[test]
    fn centre_pixel_is_on_axis() {
        let rig = h20t();
        let o = offset_angles(&rig.wide, 1.0, 960.0, 540.0);
        assert!(close(o.phi_u_deg, 0.0, 1e-12) && close(o.theta_v_deg, 0.0, 1e-12));
    }

    #[test]
    fn offsets_have_spec_signs_and_reach_half_fov_at_edges() {
        let rig = h20t();
        let (fov_u, fov_v) = rig.wide.fov_deg(1.0);
        let right_edge = offset_angles(&rig.wide, 1.0, 1920.0, 540.0);
        assert!(close(right_edge.phi_u_deg, fov_u / 2.0, 1e-9));
        let top_edge = offset_angles(&rig.wide, 1.0, 960.0, 0.0);
        assert!(
            close(top_edge.theta_v_deg, fov_v / 2.0, 1e-9),
            "{top_edge:?}"
        );
        // The linear paper form agrees at the edges and the centre, differs in between.
        let lin = offset_angles_linear(&rig.wide, 1.0, 1920.0, 0.0);
        assert!(close(lin.phi_u_deg, fov_u / 2.0, 1e-9));
        assert!(close(lin.theta_v_deg, fov_v / 2.0, 1e-9));
    }

    #[test]
    fn linear_form_underestimates_between_centre_and_edge() {
        // Why alight uses the pinhole form: 40 px right of centre on the wide lens, the paper's
        // linear mapping says 1.46 deg where the pinhole ray is at atan(40 / 1373.6) = 1.67 deg.
        let rig = h20t();
        let exact = offset_angles(&rig.wide, 1.0, 1000.0, 540.0);
        let linear = offset_angles_linear(&rig.wide, 1.0, 1000.0, 540.0);
        let (fx, ..) = rig.wide.intrinsics_px(1.0);
        assert!(close(
            exact.phi_u_deg,
            (40.0 / fx).atan().to_degrees(),
            1e-12
        ));
        assert!(
            exact.phi_u_deg - linear.phi_u_deg > 0.2,
            "{exact:?} {linear:?}"
        );
    }

    #[test]
    fn a_pad_keeps_its_area_across_a_distorted_frame() {
        let mut rig = h20t();
        let plain = rig.wide.clone();
        let corners = [
            [900.0, 500.0],
            [1000.0, 500.0],
            [1000.0, 600.0],
            [900.0, 600.0],
        ];
        assert_eq!(
            undistorted_area_fraction(&plain, 1.0, &corners),
            pixel_area_fraction(&corners, 1920, 1080)
        );
        let (fx, fy, cx, cy) = plain.intrinsics_px(1.0);
        rig.wide.calibrations = vec![crate::camera::ZoomCalibration {
            zoom: 1.0,
            calibration: crate::camera::Calibration {
                fx_px: fx,
                fy_px: fy,
                cx_px: cx,
                cy_px: cy,
                distortion: [-0.2, 0.05, 0.0, 0.0, 0.0],
            },
        }];
        // The same square on the normalized plane (the same pad at the same range), at the
        // centre and in a corner, imaged through the distortion.
        let square_at = |x0: f64, y0: f64| {
            [[0.0, 0.0], [0.04, 0.0], [0.04, 0.04], [0.0, 0.04]].map(|[dx, dy]| {
                let (x, y): (f64, f64) = (x0 + dx, y0 + dy);
                pixel_of_offset(
                    &rig.wide,
                    1.0,
                    OffsetAngles {
                        phi_u_deg: x.atan().to_degrees(),
                        theta_v_deg: (-y).atan().to_degrees(),
                    },
                )
                .into()
            })
        };
        let want = 0.04 * 0.04 * fx * fy / (1920.0 * 1080.0);
        for (x0, y0) in [(-0.02, -0.02), (0.55, 0.3)] {
            let px: [[f64; 2]; 4] = square_at(x0, y0);
            let raw = pixel_area_fraction(&px, 1920, 1080);
            let s_p = undistorted_area_fraction(&rig.wide, 1.0, &px);
            assert!(
                close(s_p, want, 1e-6 * want),
                "{s_p} vs {want} at {x0}, {y0}"
            );
            if x0 > 0.0 {
                assert!(raw < 0.85 * want, "the corner's raw area {raw} vs {want}");
            }
        }
    }

    #[test]
    fn pixel_of_offset_inverts_offset_angles_with_distortion() {
        let mut rig = h20t();
        rig.wide.calibrations = vec![crate::camera::ZoomCalibration {
            zoom: 1.0,
            calibration: crate::camera::Calibration {
                fx_px: 1370.0,
                fy_px: 1030.0,
                cx_px: 955.0,
                cy_px: 545.0,
                distortion: [-0.1, 0.02, 0.001, -0.0005, 0.0],
            },
        }];
        for (u, v) in [(100.0, 80.0), (960.0, 540.0), (1700.0, 1000.0)] {
            let o = offset_angles(&rig.wide, 1.0, u, v);
            let (u2, v2) = pixel_of_offset(&rig.wide, 1.0, o);
            assert!(
                close(u, u2, 1e-6) && close(v, v2, 1e-6),
                "{u},{v} -> {u2},{v2}"
            );
        }
    }

    #[test]
    fn direction_reduces_to_spec_sums_on_axis() {
        let g = GimbalAngles {
            phi_g_deg: 30.0,
            theta_g_deg: 60.0,
        };
        let (phi, theta) = direction_deg(g, OffsetAngles::default());
        assert!(close(phi, 30.0, 1e-9) && close(theta, 60.0, 1e-9));
        // Small offsets: tilt adds directly; pan is scaled by 1 / sin(theta_g).
        let (phi, theta) = direction_deg(
            g,
            OffsetAngles {
                phi_u_deg: 0.0,
                theta_v_deg: 2.0,
            },
        );
        assert!(close(phi, 30.0, 1e-9) && close(theta, 62.0, 1e-9));
        let (_, theta) = direction_deg(
            GimbalAngles {
                phi_g_deg: 0.0,
                theta_g_deg: 90.0,
            },
            OffsetAngles {
                phi_u_deg: 2.0,
                theta_v_deg: 0.0,
            },
        );
        assert!(close(theta, 90.0, 1e-9));
    }

    #[test]
    fn direction_near_nadir_gives_true_bearing() {
        // Gimbal straight down, pad right of centre: the pad is to the right (phi 90), 5 deg
        // from nadir. The paper's sum would say phi = 5, theta = 0.
        let (phi, theta) = direction_deg(
            GimbalAngles::DOWN,
            OffsetAngles {
                phi_u_deg: 5.0,
                theta_v_deg: 0.0,
            },
        );
        assert!(close(phi, 90.0, 1e-9) && close(theta, 5.0, 1e-9));
        // Above centre = forward.
        let (phi, theta) = direction_deg(
            GimbalAngles::DOWN,
            OffsetAngles {
                phi_u_deg: 0.0,
                theta_v_deg: 4.0,
            },
        );
        assert!(close(phi, 0.0, 1e-9) && close(theta, 4.0, 1e-9));
        // Straight down exactly: phi defined as 0.
        assert_eq!(
            direction_deg(GimbalAngles::DOWN, OffsetAngles::default()),
            (0.0, 0.0)
        );
    }

    #[test]
    fn dji_pitch_convention() {
        let g = GimbalAngles::from_dji(-90.0, 370.0);
        assert!(close(g.theta_g_deg, 0.0, 1e-12) && close(g.phi_g_deg, 10.0, 1e-9));
        assert!(close(
            GimbalAngles::from_dji(0.0, 0.0).theta_g_deg,
            90.0,
            1e-12
        ));
        assert!(close(g.dji_pitch_deg(), -90.0, 1e-12));
    }

    #[test]
    fn shoelace_of_unit_square_and_triangle() {
        let sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert_eq!(shoelace_area(&sq), 4.0);
        let mut rev = sq;
        rev.reverse();
        assert_eq!(shoelace_area(&rev), 4.0);
        assert_eq!(shoelace_area(&[[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]]), 6.0);
        // 96 x 54 px square region of a 1920 x 1080 frame is 1/400 of it.
        let c = [[0.0, 0.0], [96.0, 0.0], [96.0, 54.0], [0.0, 54.0]];
        assert!(close(
            pixel_area_fraction(&c, 1920, 1080),
            1.0 / 400.0,
            1e-15
        ));
    }

    #[test]
    fn tag_axis_angle_from_homography() {
        // A rotation by +30 deg in image coordinates (clockwise on screen, v down).
        let (s, c) = 30f64.to_radians().sin_cos();
        let h = [
            [10.0 * c, -10.0 * s, 500.0],
            [10.0 * s, 10.0 * c, 300.0],
            [0.0, 0.0, 1.0],
        ];
        assert!(close(tag_x_axis_angle_deg(&h), 30.0, 1e-9));
        let p = project(&h, [1.0, 0.0]);
        assert!(close(p[0], 500.0 + 10.0 * c, 1e-9) && close(p[1], 300.0 + 10.0 * s, 1e-9));
    }

    #[test]
    fn tag_axis_angle_is_the_image_direction_at_the_centre_under_perspective() {
        // A tilted tag: a perspective term in the last row.
        let h = [[40.0, -8.0, 900.0], [12.0, 38.0, 600.0], [0.02, -0.01, 1.0]];
        // The image direction of the x axis at the centre, numerically.
        let eps = 1e-6;
        let (a, b) = (project(&h, [-eps, 0.0]), project(&h, [eps, 0.0]));
        let expected = (b[1] - a[1]).atan2(b[0] - a[0]).to_degrees();
        assert!(close(tag_x_axis_angle_deg(&h), expected, 1e-6));
        // Unchanged by moving the image origin (T(s) H: a region of interest) and by the
        // homography's scale, negative included.
        let sft = [-700.0, 250.0];
        let [r0, r1, r2] = h;
        let moved = [
            [0, 1, 2].map(|c| r0[c] + sft[0] * r2[c]),
            [0, 1, 2].map(|c| r1[c] + sft[1] * r2[c]),
            r2,
        ];
        assert!(close(tag_x_axis_angle_deg(&moved), expected, 1e-6));
        let scaled = h.map(|r| r.map(|v| -3.0 * v));
        assert!(close(tag_x_axis_angle_deg(&scaled), expected, 1e-6));
        // SPEC's affine form differs here by degrees.
        let affine = h[1][0].atan2(h[0][0]).to_degrees();
        assert!((affine - expected).abs() > 1.0, "{affine} vs {expected}");
    }
}
