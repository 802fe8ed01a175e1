//! Camera pose: where the camera is and how it points, in the world's NED frame.
//!
//! The camera frame is OpenCV's: `x` right, `y` down in the image, `z` along the optical axis.
//! It is built from the same level-frame basis as `alight_core::geometry::ray_level_frame`
//! (axis, right, up for gimbal angles `phi_g`, `theta_g`), then turned by the drone's heading.
//! Drone roll and pitch are ignored: the gimbal is stabilised.

use crate::optics::Intrinsics;
use crate::world::PadPose;
use alight_core::geometry::{direction_of_ray, OffsetAngles};
use alight_core::GimbalAngles;
use nalgebra::{Matrix3, Vector3};

/// A camera at a position with an orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// Camera centre, NED m.
    pub position_ned: Vector3<f64>,
    /// Columns: the camera's `x`, `y`, `z` axes in NED (camera to NED rotation).
    pub rotation: Matrix3<f64>,
    /// Drone heading, degrees clockwise from north.
    pub heading_deg: f64,
}

impl CameraPose {
    pub fn new(position_ned: Vector3<f64>, heading_deg: f64, gimbal: GimbalAngles) -> Self {
        let (sp, cp) = gimbal.phi_g_deg.to_radians().sin_cos();
        let (st, ct) = gimbal.theta_g_deg.to_radians().sin_cos();
        // Level frame: x forward, y right, z down (as in ray_level_frame).
        let axis = Vector3::new(st * cp, st * sp, ct);
        let right = Vector3::new(-sp, cp, 0.0);
        let up = Vector3::new(ct * cp, ct * sp, -st);
        let level = Matrix3::from_columns(&[right, -up, axis]);
        CameraPose {
            position_ned,
            rotation: level_to_ned(heading_deg) * level,
            heading_deg,
        }
    }

    /// The same camera turned by `tilt`, a rotation of the level frame (forward, right, down):
    /// the part of the airframe's roll and pitch the gimbal has not yet cancelled.
    pub fn tilted(mut self, tilt: &Matrix3<f64>) -> Self {
        let h = level_to_ned(self.heading_deg);
        self.rotation = h * tilt * h.transpose() * self.rotation;
        self
    }

    /// A world point in camera coordinates.
    pub fn to_camera(&self, p_ned: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.transpose() * (p_ned - self.position_ned)
    }

    /// True offset angles of a world point from the optical axis (SPEC §3 signs), or `None`
    /// when it is behind the camera.
    pub fn offset_of(&self, p_ned: &Vector3<f64>) -> Option<OffsetAngles> {
        let c = self.to_camera(p_ned);
        (c.z > 1e-9).then(|| OffsetAngles {
            phi_u_deg: (c.x / c.z).atan().to_degrees(),
            theta_v_deg: (-c.y / c.z).atan().to_degrees(),
        })
    }

    /// True direction `(phi, theta)` in degrees from the camera to a world point (SPEC §3).
    pub fn direction_to(&self, p_ned: &Vector3<f64>) -> (f64, f64) {
        let d = level_to_ned(self.heading_deg).transpose() * (p_ned - self.position_ned);
        direction_of_ray(&d)
    }

    /// Homography from a horizontal plane at `height_m` (m up; plane coordinates north, east
    /// in metres) to pixels of `camera`'s pinhole (its distortion ignored).
    pub fn plane_homography(&self, camera: &Intrinsics, height_m: f64) -> Matrix3<f64> {
        let (fx, fy, cx, cy) = (camera.fx_px, camera.fy_px, camera.cx_px, camera.cy_px);
        let k = Matrix3::new(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0);
        let rt = self.rotation.transpose();
        let t = rt * (Vector3::new(0.0, 0.0, -height_m) - self.position_ned);
        k * Matrix3::from_columns(&[rt.column(0).into_owned(), rt.column(1).into_owned(), t])
    }

    /// The homography from pad units (`x` right, `y` down as drawn, homogeneous) to pixels of
    /// the undistorted frame, the pad lying on its surface plane (tilted on a deck).
    pub fn surface_homography(&self, camera: &Intrinsics, pad: &PadPose) -> Matrix3<f64> {
        let (fx, fy, cx, cy) = (camera.fx_px, camera.fy_px, camera.cx_px, camera.cy_px);
        let k = Matrix3::new(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0);
        let rt = self.rotation.transpose();
        let o = pad.point_ned([0.0, 0.0]);
        let ex = pad.point_ned([1.0, 0.0]) - o;
        let ey = pad.point_ned([0.0, 1.0]) - o;
        k * Matrix3::from_columns(&[rt * ex, rt * ey, rt * (o - self.position_ned)])
    }

    /// Pixel of a world point through `camera` (distortion included), or `None` behind the
    /// camera.
    pub fn pixel_of(&self, camera: &Intrinsics, p_ned: &Vector3<f64>) -> Option<(f64, f64)> {
        camera.project(&self.to_camera(p_ned))
    }
}

/// Rotation from the level frame (forward, right, down) to NED for a heading.
pub fn level_to_ned(heading_deg: f64) -> Matrix3<f64> {
    let (s, c) = heading_deg.to_radians().sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_core::geometry::direction_deg;

    #[test]
    fn direction_matches_core_geometry_for_offsets() {
        let g = GimbalAngles {
            phi_g_deg: 25.0,
            theta_g_deg: 55.0,
        };
        let pose = CameraPose::new(Vector3::new(3.0, -4.0, -30.0), 40.0, g);
        let target = Vector3::new(20.0, 10.0, 0.0);
        let o = pose.offset_of(&target).unwrap();
        let from_core = direction_deg(g, o);
        let truth = pose.direction_to(&target);
        assert!(
            (from_core.0 - truth.0).abs() < 1e-9,
            "{from_core:?} {truth:?}"
        );
        assert!(
            (from_core.1 - truth.1).abs() < 1e-9,
            "{from_core:?} {truth:?}"
        );
    }

    #[test]
    fn nadir_camera_sees_north_up_east_right() {
        let pose = CameraPose::new(Vector3::new(0.0, 0.0, -10.0), 0.0, GimbalAngles::DOWN);
        let o = pose.offset_of(&Vector3::new(1.0, 0.0, 0.0)).unwrap();
        assert!(o.theta_v_deg > 5.0 && o.phi_u_deg.abs() < 1e-9, "{o:?}");
        let o = pose.offset_of(&Vector3::new(0.0, 1.0, 0.0)).unwrap();
        assert!(o.phi_u_deg > 5.0 && o.theta_v_deg.abs() < 1e-9, "{o:?}");
    }

    #[test]
    fn surface_homography_agrees_with_point_projection_on_a_tilted_deck() {
        let hw = crate::hardware::Hardware::h20t();
        let g = GimbalAngles {
            phi_g_deg: 5.0,
            theta_g_deg: 20.0,
        };
        let pose = CameraPose::new(Vector3::new(1.0, 2.0, -15.0), 30.0, g);
        let camera = Intrinsics::of_model(&hw.rig.wide, 1.0);
        let pad = PadPose {
            north_m: 4.0,
            east_m: 3.0,
            height_m: 0.4,
            yaw_deg: 25.0,
            side_m: 1.5,
            slope_ne: [0.08, -0.05],
        };
        let h = pose.surface_homography(&camera, &pad);
        for p in [[0.3, -0.2], [-0.5, 0.5], [0.0, 0.0]] {
            let (u, v) = camera_pinhole(&camera, &pose.to_camera(&pad.point_ned(p)));
            let q = h * Vector3::new(p[0], p[1], 1.0);
            assert!((q.x / q.z - u).abs() < 1e-6 && (q.y / q.z - v).abs() < 1e-6);
        }
    }

    fn camera_pinhole(c: &Intrinsics, p: &Vector3<f64>) -> (f64, f64) {
        (c.fx_px * p.x / p.z + c.cx_px, c.fy_px * p.y / p.z + c.cy_px)
    }

    #[test]
    fn plane_homography_agrees_with_point_projection() {
        let hw = crate::hardware::Hardware::h20t();
        let g = GimbalAngles {
            phi_g_deg: -10.0,
            theta_g_deg: 40.0,
        };
        let pose = CameraPose::new(Vector3::new(0.0, 0.0, -25.0), 200.0, g);
        let camera = Intrinsics::of_model(&hw.rig.wide, 1.0);
        let h = pose.plane_homography(&camera, 3.0);
        let p = Vector3::new(-12.0, -6.0, -3.0);
        let (u, v) = pose.pixel_of(&camera, &p).unwrap();
        let q = h * Vector3::new(p.x, p.y, 1.0);
        assert!((q.x / q.z - u).abs() < 1e-6 && (q.y / q.z - v).abs() < 1e-6);
    }
}
