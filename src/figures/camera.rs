//! The orbit camera: yaw all the way round, pitch, distance, a target that may follow the body.

use glam::{Mat4, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct OrbitCamera {
    /// Radians about the vertical axis; 0 looks at the body's front (from +Z).
    pub yaw: f32,
    /// Radians above the horizon.
    pub pitch: f32,
    pub distance: f32,
    pub target: Vec3,
    /// Keep the target over the pelvis as the body travels.
    pub follow: bool,
}

pub const FOV_Y: f32 = 0.75;
const MIN_PITCH: f32 = -0.2;
const MAX_PITCH: f32 = 1.45;
/// The pitch the orbit allows, radians (below the floor a little, to nearly overhead).
pub const PITCH_RANGE: (f32, f32) = (MIN_PITCH, MAX_PITCH);
/// The orbit's nearest and farthest distance, metres.
pub const DISTANCE_RANGE: (f32, f32) = (0.8, 25.0);

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera { yaw: 0.5, pitch: 0.2, distance: 4.2, target: Vec3::new(0.0, 0.85, 0.0), follow: true }
    }
}

impl OrbitCamera {
    pub fn eye(&self) -> Vec3 {
        let dir =
            Vec3::new(self.pitch.cos() * self.yaw.sin(), self.pitch.sin(), self.pitch.cos() * self.yaw.cos());
        self.target + dir * self.distance
    }

    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let view = Mat4::look_at_rh(self.eye(), self.target, Vec3::Y);
        let proj = Mat4::perspective_rh(FOV_Y, aspect.max(1e-3), 0.05, 100.0);
        proj * view
    }

    /// Drag by a fraction of the view (`dx`, `dy` in [-1, 1] for a full width/height).
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw = (self.yaw - dx * std::f32::consts::PI).rem_euclid(std::f32::consts::TAU);
        self.pitch = (self.pitch + dy * 1.5).clamp(MIN_PITCH, MAX_PITCH);
    }

    /// Pan in the view plane by a fraction of the view.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let forward = (self.target - self.eye()).normalize();
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        let up = right.cross(forward);
        let scale = self.distance * (FOV_Y * 0.5).tan() * 2.0;
        self.target += (-right * dx + up * dy) * scale;
        self.follow = false;
    }

    /// `steps` > 0 zooms in.
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * (-steps * 0.1).exp()).clamp(DISTANCE_RANGE.0, DISTANCE_RANGE.1);
    }

    pub fn set_angles(&mut self, yaw: f32, pitch: f32) {
        self.yaw = yaw.rem_euclid(std::f32::consts::TAU);
        self.pitch = pitch.clamp(MIN_PITCH, MAX_PITCH);
    }

    /// Follows a point on the body (the pelvis), keeping the camera's height steady.
    pub fn track(&mut self, pelvis: Vec3) {
        if self.follow {
            self.target.x = pelvis.x;
            self.target.z = pelvis.z;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orbit_goes_all_the_way_round_and_pitch_is_bounded() {
        let mut c = OrbitCamera::default();
        let start = c.eye();
        for _ in 0..8 {
            c.orbit(0.25, 0.0);
        }
        assert!((c.eye() - start).length() < 1e-3, "eight eighth-turns bring the camera back");
        c.orbit(0.0, 100.0);
        assert!(c.pitch <= MAX_PITCH && c.eye().y > c.target.y);
        c.orbit(0.0, -100.0);
        assert!(c.pitch >= MIN_PITCH);
    }

    #[test]
    fn zoom_pan_and_follow() {
        let mut c = OrbitCamera::default();
        let d = c.distance;
        c.zoom(1.0);
        assert!(c.distance < d);
        c.zoom(-1000.0);
        assert_eq!(c.distance, 25.0);
        c.track(Vec3::new(2.0, 0.3, 1.0));
        assert_eq!((c.target.x, c.target.z), (2.0, 1.0));
        c.pan(0.1, 0.0);
        assert!(!c.follow);
        let t = c.target;
        c.track(Vec3::ZERO);
        assert_eq!(c.target, t);
    }

    #[test]
    fn target_projects_to_the_view_centre() {
        let c = OrbitCamera::default();
        let p = c.view_proj(1.5).project_point3(c.target);
        assert!(p.x.abs() < 1e-5 && p.y.abs() < 1e-5);
    }
}
