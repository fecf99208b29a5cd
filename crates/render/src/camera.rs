//! The pinhole camera of the contract that other tools rely on.
//!
//! forward = normalize(target - eye), right = normalize(forward x up),
//! up' = right x forward. The ray of pixel (px, py), py = 0 the top row, goes
//! through the pixel centre: direction = normalize(forward + sx right + sy up')
//! with sx = (2 (px + 0.5) / W - 1) tan(fov / 2) W / H and
//! sy = (1 - 2 (py + 0.5) / H) tan(fov / 2); fov is the vertical field of view.

use glam::{DMat4, DVec3, DVec4};

use crate::RenderError;

/// A pinhole camera and the image size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// The centre of projection.
    pub eye: DVec3,
    /// A point the camera looks at.
    pub target: DVec3,
    /// Roughly up; made orthogonal to the view direction.
    pub up: DVec3,
    /// Vertical field of view, degrees, in (0, 180).
    pub fov_degrees: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// The camera's orthonormal frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Unit view direction.
    pub forward: DVec3,
    /// Unit right vector.
    pub right: DVec3,
    /// Unit up vector, orthogonal to both.
    pub up: DVec3,
}

/// The ray directions of a camera's pixels ([`Camera::pixel_rays`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelRays {
    frame: Frame,
    tan: f64,
    width: f64,
    height: f64,
}

impl PixelRays {
    /// The unit direction of the ray through the centre of pixel (px, py), as
    /// the module documentation defines it.
    pub fn ray(&self, px: u32, py: u32) -> DVec3 {
        let (w, h, t, f) = (self.width, self.height, self.tan, &self.frame);
        let sx = (2.0 * (f64::from(px) + 0.5) / w - 1.0) * t * w / h;
        let sy = (1.0 - 2.0 * (f64::from(py) + 0.5) / h) * t;
        (f.forward + f.right * sx + f.up * sy).normalize()
    }

    /// The same rays as a linear function of the framebuffer position (x, y)
    /// (pixel (px, py) has its centre at px + 0.5, py + 0.5): the ray is
    /// normalize(base + x X + y Y), for shaders.
    pub fn linear(&self) -> LinearRays {
        let (w, h, t, f) = (self.width, self.height, self.tan, &self.frame);
        LinearRays {
            base: f.forward - f.right * (t * w / h) + f.up * t,
            x: f.right * (2.0 * t / h),
            y: -f.up * (2.0 * t / h),
        }
    }
}

/// Pixel rays as base + x X + y Y ([`PixelRays::linear`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearRays {
    /// The (unnormalized) ray at framebuffer position (0, 0).
    pub base: DVec3,
    /// Its change per pixel to the right.
    pub x: DVec3,
    /// Its change per pixel down.
    pub y: DVec3,
}

impl Camera {
    /// The documented default view of a domain: from direction (0.6, 0.45, 0.85)
    /// of the box centre, at the distance where the box's bounding sphere just
    /// touches the top and bottom of the view (35 degree vertical field of view);
    /// y is up.
    pub fn framing(min: DVec3, max: DVec3, width: u32, height: u32) -> Self {
        let centre = (min + max) * 0.5;
        let radius = (max - min).length() * 0.5;
        let fov_degrees: f64 = 35.0;
        let distance = radius / (fov_degrees.to_radians() * 0.5).sin();
        let eye = centre + DVec3::new(0.6, 0.45, 0.85).normalize() * distance;
        Self {
            eye,
            target: centre,
            up: DVec3::Y,
            fov_degrees,
            width,
            height,
        }
    }

    /// Checks the parameters, naming the first one that is wrong.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |what: &'static str, m: String| Err(RenderError::BadCamera { what, message: m });
        if !(self.eye.is_finite() && self.target.is_finite() && self.up.is_finite()) {
            return bad("--eye/--target/--up", "must be finite".into());
        }
        if (self.target - self.eye).length() <= 0.0 {
            return bad(
                "--target",
                format!("equals --eye {}; the camera needs a direction", self.eye),
            );
        }
        let f = (self.target - self.eye).normalize();
        if self.up.length() == 0.0 || f.cross(self.up.normalize()).length() < 1e-9 {
            return bad("--up", format!("{} is parallel to the view direction {f}", self.up));
        }
        if !(self.fov_degrees > 0.0 && self.fov_degrees < 180.0) {
            return bad(
                "--fov",
                format!("{} degrees; expected between 0 and 180", self.fov_degrees),
            );
        }
        if self.width == 0 || self.height == 0 {
            return bad(
                "--size",
                format!("{}x{}; expected at least 1x1", self.width, self.height),
            );
        }
        Ok(())
    }

    /// The orthonormal frame.
    pub fn frame(&self) -> Frame {
        let forward = (self.target - self.eye).normalize();
        let right = forward.cross(self.up).normalize();
        Frame {
            forward,
            right,
            up: right.cross(forward),
        }
    }

    /// The unit direction of the ray through the centre of pixel (px, py).
    pub fn ray(&self, px: u32, py: u32) -> DVec3 {
        self.pixel_rays().ray(px, py)
    }

    /// The rays of every pixel, with the frame and the field of view's tangent
    /// computed once (for renderers that trace every pixel).
    pub fn pixel_rays(&self) -> PixelRays {
        PixelRays {
            frame: self.frame(),
            tan: (self.fov_degrees.to_radians() * 0.5).tan(),
            width: f64::from(self.width),
            height: f64::from(self.height),
        }
    }

    /// View-projection matrix (right-handed view, depth 0..1 between `near` and
    /// `far`) for points given relative to `origin`; its rasterized pixel centres
    /// are exactly the rays of [`Camera::ray`].
    pub fn view_projection(&self, origin: DVec3, near: f64, far: f64) -> DMat4 {
        let f = self.frame();
        let eye = self.eye - origin;
        let view = DMat4::from_cols(
            DVec4::new(f.right.x, f.up.x, -f.forward.x, 0.0),
            DVec4::new(f.right.y, f.up.y, -f.forward.y, 0.0),
            DVec4::new(f.right.z, f.up.z, -f.forward.z, 0.0),
            DVec4::new(-f.right.dot(eye), -f.up.dot(eye), f.forward.dot(eye), 1.0),
        );
        let aspect = f64::from(self.width) / f64::from(self.height);
        DMat4::perspective_rh(self.fov_degrees.to_radians(), aspect, near, far) * view
    }

    /// Near and far planes that enclose a box (points relative to anything), for
    /// the depth buffer: the far plane past the box, the near plane a small
    /// fraction of it (but never behind the eye).
    pub fn depth_range(&self, min: DVec3, max: DVec3) -> (f64, f64) {
        let f = self.frame().forward;
        let mut far: f64 = 0.0;
        for n in 0..8 {
            let c = DVec3::new(
                if n & 1 == 0 { min.x } else { max.x },
                if n & 2 == 0 { min.y } else { max.y },
                if n & 4 == 0 { min.z } else { max.z },
            );
            far = far.max(f.dot(c - self.eye));
        }
        let far = far.max(1e-6) * 1.01;
        (far * 1e-5, far)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            eye: DVec3::new(1.1, 0.7, 1.5),
            target: DVec3::new(0.05, -0.02, 0.0),
            up: DVec3::Y,
            fov_degrees: 40.0,
            width: 96,
            height: 64,
        }
    }

    #[test]
    fn linear_rays_are_the_pixel_rays_at_pixel_centres() {
        let rays = camera().pixel_rays();
        let l = rays.linear();
        for (px, py) in [(0, 0), (95, 63), (40, 17), (95, 0)] {
            let (x, y) = (f64::from(px) + 0.5, f64::from(py) + 0.5);
            let d = (l.base + l.x * x + l.y * y).normalize();
            assert!((d - rays.ray(px, py)).length() < 1e-12, "{px},{py}");
        }
    }

    #[test]
    fn projection_maps_each_pixel_ray_to_its_pixel_centre() {
        let c = camera();
        let origin = DVec3::new(-1.0, -0.8, -0.6);
        let m = c.view_projection(origin, 0.01, 10.0);
        for (px, py) in [(0, 0), (95, 63), (40, 17), (95, 0)] {
            let p = c.eye - origin + c.ray(px, py) * 2.0;
            let clip = m * p.extend(1.0);
            let ndc = clip.truncate() / clip.w;
            let x = (ndc.x + 1.0) * 0.5 * 96.0;
            let y = (1.0 - ndc.y) * 0.5 * 64.0;
            assert!(
                (x - (px as f64 + 0.5)).abs() < 1e-9 && (y - (py as f64 + 0.5)).abs() < 1e-9,
                "{px},{py}: {x},{y}"
            );
            assert!((0.0..=1.0).contains(&ndc.z));
        }
    }

    #[test]
    fn centre_ray_is_forward_and_rows_go_down() {
        let c = Camera {
            width: 3,
            height: 3,
            ..camera()
        };
        assert!((c.ray(1, 1) - c.frame().forward).length() < 1e-12);
        assert!(c.ray(1, 0).dot(c.frame().up) > 0.0, "row 0 is the top");
        assert!(c.ray(2, 1).dot(c.frame().right) > 0.0);
    }

    #[test]
    fn bad_cameras_name_the_parameter() {
        let same = Camera {
            target: camera().eye,
            ..camera()
        };
        assert!(same.validate().unwrap_err().to_string().contains("--target"));
        let parallel = Camera {
            up: camera().target - camera().eye,
            ..camera()
        };
        assert!(parallel.validate().unwrap_err().to_string().contains("--up"));
        let fov = Camera {
            fov_degrees: 180.0,
            ..camera()
        };
        assert!(fov.validate().unwrap_err().to_string().contains("--fov"));
        assert!(Camera { width: 0, ..camera() }.validate().is_err());
        assert!(camera().validate().is_ok());
    }
}
