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
    /// The host's own matrices, where the camera came from them
    /// ([`Camera::from_matrices`]): the depth buffer then holds the host's
    /// depth, so that a host's pass can share it. `None`: cellmarch's own
    /// perspective, its near and far planes fitted to the domain.
    pub host: Option<HostMatrices>,
    /// A shift of every pixel's ray, in pixels right and down, from the
    /// pixel's centre: 0 is the contract; anti-aliasing's sub-pixel samples
    /// ([`crate::render_antialiased`]) shift it within -0.5..0.5.
    pub pixel_offset: [f64; 2],
}

/// A host's view and projection matrices (world to view, view to wgpu's clip
/// space, depth 0..1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HostMatrices {
    /// World to view.
    pub view: DMat4,
    /// View to clip.
    pub projection: DMat4,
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
    offset: [f64; 2],
}

impl PixelRays {
    /// The unit direction of the ray through the centre of pixel (px, py), as
    /// the module documentation defines it.
    pub fn ray(&self, px: u32, py: u32) -> DVec3 {
        let (w, h, t, f) = (self.width, self.height, self.tan, &self.frame);
        let [ox, oy] = self.offset;
        let sx = (2.0 * (f64::from(px) + 0.5 + ox) / w - 1.0) * t * w / h;
        let sy = (1.0 - 2.0 * (f64::from(py) + 0.5 + oy) / h) * t;
        (f.forward + f.right * sx + f.up * sy).normalize()
    }

    /// The same rays as a linear function of the framebuffer position (x, y)
    /// (pixel (px, py) has its centre at px + 0.5, py + 0.5): the ray is
    /// normalize(base + x X + y Y), for shaders.
    pub fn linear(&self) -> LinearRays {
        let (w, h, t, f) = (self.width, self.height, self.tan, &self.frame);
        let (x, y) = (f.right * (2.0 * t / h), -f.up * (2.0 * t / h));
        LinearRays {
            base: f.forward - f.right * (t * w / h) + f.up * t + x * self.offset[0] + y * self.offset[1],
            x,
            y,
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

/// The widest pixel (at unit view depth) for which the GPU draws cells.
pub const MAX_PIXEL_SPAN: f64 = 1.0;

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
            host: None,
            pixel_offset: [0.0; 2],
        }
    }

    /// The camera of a host's view and projection matrices (glam, wgpu's clip
    /// space: x right, y up, depth 0..1) for an image of `width` x `height`:
    /// its eye, direction, up and field of view are read from the matrices,
    /// which must be a symmetric perspective whose aspect is the image's (as
    /// `DMat4::perspective_rh` or `perspective_infinite_reverse_rh`
    /// make) and whose image is not mirrored against cellmarch's convention
    /// right = forward x up (a right-handed view: `look_at_rh`); the depth
    /// written is the host's, reversed Z included. Other projections are
    /// refused with the reason.
    pub fn from_matrices(view: DMat4, projection: DMat4, width: u32, height: u32) -> Result<Self, RenderError> {
        let bad = |message: String| RenderError::BadCamera {
            what: "projection",
            message,
        };
        if !(view.is_finite() && projection.is_finite()) || view.determinant() == 0.0 {
            return Err(bad("the view and projection must be finite and invertible".into()));
        }
        let eye = view.inverse().transform_point3(DVec3::ZERO);
        let to_world = (projection * view).inverse();
        if !to_world.is_finite() {
            return Err(bad("the projection is not invertible".into()));
        }
        // Points on a plane of constant clip depth, relative to the eye.
        let at = |x: f64, y: f64, depth: f64| to_world.project_point3(DVec3::new(x, y, depth)) - eye;
        let centre = at(0.0, 0.0, 0.5);
        let (up_step, right_step) = (at(0.0, 1.0, 0.5) - centre, at(1.0, 0.0, 0.5) - centre);
        let forward = centre.normalize();
        if at(0.0, 1.0, 0.25)
            .normalize()
            .cross(at(0.0, 1.0, 0.75).normalize())
            .length()
            > 1e-6
        {
            return Err(bad(
                "not a perspective projection from the view's origin (orthographic?)".into(),
            ));
        }
        let skew = forward.dot(up_step.normalize()).abs() + forward.dot(right_step.normalize()).abs();
        if !(skew < 1e-6 && up_step.normalize().dot(right_step.normalize()).abs() < 1e-6) {
            return Err(bad("not a symmetric perspective (off-centre or skewed)".into()));
        }
        if forward.cross(up_step).dot(right_step) <= 0.0 {
            return Err(bad(
                "the image is mirrored (a left-handed view?): clip x must go along forward x up, y up".into(),
            ));
        }
        let aspect = right_step.length() / up_step.length();
        let image = f64::from(width) / f64::from(height.max(1));
        if (aspect / image - 1.0).abs() > 1e-4 {
            return Err(bad(format!(
                "its aspect {aspect:.6} is not the image's {width}x{height} ({image:.6})"
            )));
        }
        let tan_half = up_step.length() / centre.length();
        let camera = Self {
            eye,
            target: eye + forward,
            up: up_step.normalize(),
            fov_degrees: 2.0 * tan_half.atan().to_degrees(),
            width,
            height,
            host: Some(HostMatrices { view, projection }),
            pixel_offset: [0.0; 2],
        };
        camera.validate()?;
        Ok(camera)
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
        if !self.pixel_offset.iter().all(|o| o.abs() <= 0.5) {
            return bad(
                "pixel_offset",
                format!("{:?}; expected within -0.5..0.5 pixels", self.pixel_offset),
            );
        }
        Ok(())
    }

    /// The width of a pixel at unit view depth.
    pub fn pixel_span(&self) -> f64 {
        2.0 * (self.fov_degrees.to_radians() * 0.5).tan() / f64::from(self.height)
    }

    /// Checks that the GPU can draw cells for this camera: their boxes are drawn
    /// a sixteenth of a pixel larger (so that the rasterizer's snapping drops no
    /// pixel), which where a pixel spans more than its depth (a field of view
    /// near 180 degrees, a few pixels wide) would reach round the eye.
    pub fn validate_for_cells(&self) -> Result<(), RenderError> {
        let span = self.pixel_span();
        if span > MAX_PIXEL_SPAN {
            return Err(RenderError::BadCamera {
                what: "--fov",
                message: format!(
                    "{} degrees at {}x{}: a pixel spans {span:.3} of its depth, and the GPU draws cells \
                     where it spans at most {MAX_PIXEL_SPAN}; use a narrower --fov, a larger --size, or --cpu",
                    self.fov_degrees, self.width, self.height
                ),
            });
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
            offset: self.pixel_offset,
        }
    }

    /// View-projection matrix (right-handed view, depth 0..1 between `near` and
    /// `far`) for points given relative to `origin`; its rasterized pixel centres
    /// are exactly the rays of [`Camera::ray`].
    pub fn view_projection(&self, origin: DVec3, near: f64, far: f64) -> DMat4 {
        // The pixel offset moves the image by (2 ox / W, -2 oy / H) in clip x, y.
        let [ox, oy] = self.pixel_offset;
        let shift = DMat4::from_translation(DVec3::new(
            2.0 * ox / f64::from(self.width),
            -2.0 * oy / f64::from(self.height),
            0.0,
        ));
        if let Some(host) = &self.host {
            return shift * host.projection * host.view * DMat4::from_translation(origin);
        }
        let f = self.frame();
        let eye = self.eye - origin;
        let view = DMat4::from_cols(
            DVec4::new(f.right.x, f.up.x, -f.forward.x, 0.0),
            DVec4::new(f.right.y, f.up.y, -f.forward.y, 0.0),
            DVec4::new(f.right.z, f.up.z, -f.forward.z, 0.0),
            DVec4::new(-f.right.dot(eye), -f.up.dot(eye), f.forward.dot(eye), 1.0),
        );
        let aspect = f64::from(self.width) / f64::from(self.height);
        shift * DMat4::perspective_rh(self.fov_degrees.to_radians(), aspect, near, far) * view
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

    /// Every pixel of the image.
    pub fn all_pixels(&self) -> PixelRect {
        PixelRect {
            x: 0..self.width,
            y: 0..self.height,
        }
    }

    /// The pixels whose rays can meet the box `min`..`max` (world space): the
    /// rectangle around its corners' projections, a pixel wider on each side;
    /// the whole image where a corner is not in front of the eye.
    pub fn box_pixels(&self, min: DVec3, max: DVec3) -> PixelRect {
        let whole = self.all_pixels();
        let (f, t) = (self.frame(), (self.fov_degrees.to_radians() * 0.5).tan());
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for n in 0..8 {
            let c = DVec3::new(
                if n & 1 == 0 { min.x } else { max.x },
                if n & 2 == 0 { min.y } else { max.y },
                if n & 4 == 0 { min.z } else { max.z },
            );
            let v = c - self.eye;
            let z = v.dot(f.forward);
            if z.is_nan() || z <= 1e-9 * v.length() {
                return whole;
            }
            // The inverse of `PixelRays::ray`: pixel centres px + 0.5, py + 0.5.
            let x = v.dot(f.right) / z * h / (2.0 * t) + 0.5 * w - self.pixel_offset[0];
            let y = (1.0 - v.dot(f.up) / z / t) * 0.5 * h - self.pixel_offset[1];
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) {
            return whole;
        }
        // Pixel p's centre is at p + 0.5: keep p from floor(lo - 0.5) - 1 to ceil(hi - 0.5) + 1.
        let clamp = |v: f64, n: u32| v.clamp(0.0, f64::from(n)) as u32;
        PixelRect {
            x: clamp((x0 - 1.5).floor(), self.width)..clamp((x1 + 0.5).ceil() + 1.0, self.width),
            y: clamp((y0 - 1.5).floor(), self.height)..clamp((y1 + 0.5).ceil() + 1.0, self.height),
        }
    }
}

/// A rectangle of pixels, columns `x` and rows `y` (half-open ranges).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PixelRect {
    /// The columns.
    pub x: std::ops::Range<u32>,
    /// The rows.
    pub y: std::ops::Range<u32>,
}

impl PixelRect {
    /// Whether pixel (px, py) is inside.
    pub fn contains(&self, px: u32, py: u32) -> bool {
        self.x.contains(&px) && self.y.contains(&py)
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
            host: None,
            pixel_offset: [0.0; 2],
        }
    }

    proptest::proptest! {
        /// Every pixel whose ray meets a box lies in the box's pixel rectangle,
        /// and the rectangle is not the whole image where the box is small and
        /// in front.
        #[test]
        fn the_box_pixels_hold_every_pixel_whose_ray_meets_the_box(
            eye in proptest::array::uniform3(-3.0f64..3.0),
            target in proptest::array::uniform3(-0.5f64..0.5),
            lo in proptest::array::uniform3(-1.0f64..1.0),
            size in proptest::array::uniform3(0.0f64..0.8),
            fov in 5.0f64..150.0,
            width in 1u32..40,
            height in 1u32..40,
        ) {
            let cam = Camera {
                eye: DVec3::from_array(eye),
                target: DVec3::from_array(target),
                fov_degrees: fov,
                width,
                height,
                ..camera()
            };
            proptest::prop_assume!(cam.validate().is_ok());
            let (min, max) = (DVec3::from_array(lo), DVec3::from_array(lo) + DVec3::from_array(size));
            let rect = cam.box_pixels(min, max);
            let rays = cam.pixel_rays();
            for py in 0..height {
                for px in 0..width {
                    let (t0, t1) = crate::march::ray_box(cam.eye, rays.ray(px, py), min, max);
                    if t0.max(0.0) <= t1 {
                        proptest::prop_assert!(rect.contains(px, py), "({px}, {py}) outside {rect:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_small_box_ahead_covers_few_pixels() {
        let cam = Camera {
            eye: DVec3::new(0.0, 0.0, 10.0),
            target: DVec3::ZERO,
            ..camera()
        };
        let rect = cam.box_pixels(DVec3::splat(-0.1), DVec3::splat(0.1));
        assert!(rect.x.len() < 12 && rect.y.len() < 12, "{rect:?}");
        assert!(rect.contains(48, 32), "{rect:?}");
        let behind = cam.box_pixels(DVec3::new(-0.1, -0.1, 10.5), DVec3::new(0.1, 0.1, 11.0));
        assert_eq!(behind.x, 0..96);
        assert_eq!(behind.y, 0..64);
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

    /// The pixel (x, y) that `m` projects a point onto, and its depth.
    fn pixel_of(m: DMat4, p: DVec3, w: f64, h: f64) -> (f64, f64, f64) {
        let clip = m * p.extend(1.0);
        let ndc = clip.truncate() / clip.w;
        ((ndc.x + 1.0) * 0.5 * w, (1.0 - ndc.y) * 0.5 * h, ndc.z)
    }

    #[test]
    fn host_matrices_give_the_hosts_rays_and_depth() {
        let (eye, target) = (DVec3::new(1.1, 0.7, 1.5), DVec3::new(0.05, -0.02, 0.0));
        let aspect = 96.0 / 64.0;
        let fov = 40f64.to_radians();
        let cases = [
            (
                DMat4::look_at_rh(eye, target, DVec3::Y),
                DMat4::perspective_rh(fov, aspect, 0.1, 20.0),
            ),
            (
                DMat4::look_at_rh(eye, target, DVec3::Y),
                DMat4::perspective_infinite_reverse_rh(fov, aspect, 0.1),
            ),
        ];
        for (n, (view, projection)) in cases.into_iter().enumerate() {
            let c = Camera::from_matrices(view, projection, 96, 64).unwrap_or_else(|e| panic!("case {n}: {e}"));
            assert!((c.eye - eye).length() < 1e-9);
            assert!((c.fov_degrees - 40.0).abs() < 1e-9, "{}", c.fov_degrees);
            assert!((c.frame().forward - (target - eye).normalize()).length() < 1e-9);
            let origin = DVec3::new(-1.0, -0.8, -0.6);
            let ours = c.view_projection(origin, 0.5, 5.0);
            for (px, py) in [(0, 0), (95, 63), (40, 17)] {
                let p = c.eye + c.ray(px, py) * 2.0;
                // Our ray lands on its pixel centre in the host's projection, at the host's depth.
                let (x, y, z) = pixel_of(ours, p - origin, 96.0, 64.0);
                assert!(
                    (x - (f64::from(px) + 0.5)).abs() < 1e-7 && (y - (f64::from(py) + 0.5)).abs() < 1e-7,
                    "{px},{py}: {x},{y}"
                );
                let (.., host_z) = pixel_of(projection * view, p, 96.0, 64.0);
                assert!((z - host_z).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn other_projections_are_refused_with_the_reason() {
        let view = DMat4::look_at_rh(DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO, DVec3::Y);
        let refused =
            |projection: DMat4, w: u32, h: u32| Camera::from_matrices(view, projection, w, h).unwrap_err().to_string();
        let ortho = DMat4::orthographic_rh(-1.0, 1.0, -1.0, 1.0, 0.1, 10.0);
        assert!(refused(ortho, 64, 64).contains("orthographic"));
        let off_centre =
            DMat4::from_translation(DVec3::new(0.3, 0.0, 0.0)) * DMat4::perspective_rh(1.0, 1.0, 0.1, 10.0);
        assert!(refused(off_centre, 64, 64).contains("symmetric"));
        let square = DMat4::perspective_rh(1.0, 1.0, 0.1, 10.0);
        assert!(refused(square, 96, 64).contains("aspect"));
        let mirrored = DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0)) * square;
        assert!(refused(mirrored, 64, 64).contains("mirrored"));
        // A left-handed pair mirrors the image against right = forward x up.
        let lh = DMat4::look_at_lh(DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO, DVec3::Y);
        let err = Camera::from_matrices(lh, DMat4::perspective_lh(1.0, 1.0, 0.1, 10.0), 64, 64).unwrap_err();
        assert!(err.to_string().contains("mirrored"), "{err}");
        assert!(refused(DMat4::ZERO, 64, 64).contains("invertible"));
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
        let wide = Camera {
            fov_degrees: 179.9,
            ..camera()
        };
        assert!(wide.validate().is_ok(), "the CPU draws it");
        assert!(wide.validate_for_cells().unwrap_err().to_string().contains("--fov"));
        let one = Camera {
            width: 1,
            height: 1,
            ..camera()
        };
        assert!(one.validate_for_cells().is_ok(), "a pixel at 35 degrees");
    }
}
