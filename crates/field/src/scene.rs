//! Built-in analytic scenes, each a closure with a Lipschitz bound and a domain.
//!
//! All scenes live in the domain [-1, 1]^3 and are positive inside:
//!
//! | scene | definition | Lipschitz bound |
//! |---|---|---|
//! | `holey-sphere` | shell of mid radius 0.7 and thickness 0.08, `0.04 - abs(abs(x) - 0.7)`, minus three balls of radius 0.25 centred on the shell at 0.7 (1,0,0), 0.7 (0,1,0) and 0.7 (0,0,1) (the paper's artificial test: at 32^3 the shell is about 1.3 cells thick and a coarse grid loses it) | 1 |
//! | `sphere` | `0.8 - abs(x)` | 1 |
//! | `torus` | ring of radius 0.6 about the y axis, tube radius 0.25 | 1 |
//! | `gyroid` | `(sin kx cos ky + sin ky cos kz + sin kz cos kx) / k`, k = 2 pi / 0.6, clipped to the ball of radius 0.9 | sqrt 6 |

use glam::DVec3;

/// A field given by a function, with what narrow-band fitting needs to know.
pub trait Closure: Sync {
    /// f(x), positive inside.
    fn eval(&self, x: DVec3) -> f64;
    /// An upper bound of |grad f| over the domain.
    fn lipschitz(&self) -> f64;
    /// f at each of `xs` (points along a line, in order), into `out`; a closure
    /// may override this to reuse work between neighbouring points.
    fn eval_row(&self, xs: &[DVec3], out: &mut [f64]) {
        for (x, o) in xs.iter().zip(out) {
            *o = self.eval(*x);
        }
    }
}

/// The built-in scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Scene {
    /// A thin spherical shell with three round holes.
    HoleySphere,
    /// A ball of radius 0.8.
    Sphere,
    /// A torus about the y axis.
    Torus,
    /// A gyroid clipped to a ball.
    Gyroid,
}

const SHELL_RADIUS: f64 = 0.7;
const SHELL_HALF_THICKNESS: f64 = 0.04;
const HOLE_RADIUS: f64 = 0.25;
const GYROID_PERIOD: f64 = 0.6;

impl Scene {
    /// Every built-in scene.
    pub const ALL: [Scene; 4] = [Scene::HoleySphere, Scene::Sphere, Scene::Torus, Scene::Gyroid];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Scene::HoleySphere => "holey-sphere",
            Scene::Sphere => "sphere",
            Scene::Torus => "torus",
            Scene::Gyroid => "gyroid",
        }
    }

    /// The scene called `name`, if any.
    pub fn from_name(name: &str) -> Option<Scene> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The default domain (min, max).
    pub fn domain(self) -> (DVec3, DVec3) {
        (DVec3::splat(-1.0), DVec3::splat(1.0))
    }
}

impl Closure for Scene {
    fn eval(&self, x: DVec3) -> f64 {
        match self {
            Scene::HoleySphere => {
                let shell = SHELL_HALF_THICKNESS - (x.length() - SHELL_RADIUS).abs();
                [DVec3::X, DVec3::Y, DVec3::Z]
                    .into_iter()
                    .map(|d| (x - d * SHELL_RADIUS).length() - HOLE_RADIUS)
                    .fold(shell, f64::min)
            }
            Scene::Sphere => 0.8 - x.length(),
            Scene::Torus => {
                let ring = (x.x * x.x + x.z * x.z).sqrt() - 0.6;
                0.25 - (ring * ring + x.y * x.y).sqrt()
            }
            Scene::Gyroid => {
                let k = std::f64::consts::TAU / GYROID_PERIOD;
                let (sx, cx) = (k * x.x).sin_cos();
                let (sy, cy) = (k * x.y).sin_cos();
                let (sz, cz) = (k * x.z).sin_cos();
                let g = (sx * cy + sy * cz + sz * cx) / k;
                g.min(0.9 - x.length())
            }
        }
    }

    fn lipschitz(&self) -> f64 {
        match self {
            Scene::Gyroid => 6f64.sqrt(),
            _ => 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for s in Scene::ALL {
            assert_eq!(Scene::from_name(s.name()), Some(s));
        }
        assert_eq!(Scene::from_name("teapot"), None);
    }

    #[test]
    fn signs_at_known_points() {
        assert!(Scene::Sphere.eval(DVec3::ZERO) > 0.0);
        assert!(
            Scene::HoleySphere.eval(DVec3::new(0.0, 0.0, -0.7)) > 0.0,
            "on the shell, away from holes"
        );
        assert!(Scene::HoleySphere.eval(DVec3::new(0.7, 0.0, 0.0)) < 0.0, "in a hole");
        assert!(Scene::HoleySphere.eval(DVec3::ZERO) < 0.0);
        assert!(Scene::Torus.eval(DVec3::new(0.6, 0.0, 0.0)) > 0.0);
        assert!(Scene::Torus.eval(DVec3::ZERO) < 0.0);
    }

    #[test]
    fn lipschitz_bounds_hold_on_random_pairs() {
        let mut s = 12345u64;
        let mut rand = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for scene in Scene::ALL {
            for _ in 0..20000 {
                let a = DVec3::new(rand(), rand(), rand());
                let b = a + DVec3::new(rand(), rand(), rand()) * 0.05;
                let slope = (scene.eval(a) - scene.eval(b)).abs() / (a - b).length();
                assert!(
                    slope <= scene.lipschitz() * (1.0 + 1e-9),
                    "{} slope {slope}",
                    scene.name()
                );
            }
        }
    }
}
