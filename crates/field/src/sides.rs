//! Which side of f = 0 any point of a spline's domain lies on, also where a
//! band-limited field stores no coefficients: each brick it does not store is
//! wholly on one side of its band, found once by a flood fill from the stored
//! bricks' faces ([`Sides::new`]), and a dense table of the bricks answers
//! without hashing.

use std::collections::{HashMap, VecDeque};

use crate::bricks::{BRICK_EDGE_COEFFICIENTS, CoefficientBricks};

const BRICK_LEN: usize = BRICK_EDGE_COEFFICIENTS.pow(3);
use crate::{FieldError, check_available};

/// A brick's entry in [`Sides`]: a stored brick's slot, or one of these.
const INSIDE: u32 = u32::MAX;
const OUTSIDE: u32 = u32::MAX - 1;

/// A not-stored coefficient's side in a stored brick ([`Sides::partial`]).
const SIDE_OUTSIDE: u8 = 0;
const SIDE_INSIDE: u8 = 1;
const SIDE_UNKNOWN: u8 = 2;
/// A stored coefficient's entry there: the spreading does not pass it.
const SIDE_STORED: u8 = 3;

/// The bricks of a [`CoefficientBricks`] in a dense table: each stored one's
/// slot, each other one's side; and the sides of the coefficients a stored
/// brick leaves out (a points fit stores only those near its points).
#[derive(Debug, Clone)]
pub(crate) struct Sides {
    extent: [u32; 3],
    entries: Vec<u32>,
    /// Per stored brick with coefficients it does not store (by slot): each
    /// coefficient's side (`SIDE_*`).
    partial: HashMap<u32, Box<[u8; BRICK_LEN]>>,
    /// Per stored brick (by slot): `SIDE_INSIDE` or `SIDE_OUTSIDE` where all
    /// its coefficients are stored and share that side, else `SIDE_UNKNOWN`.
    uniform: Vec<u8>,
}

impl Sides {
    /// The table of `coefficients`' bricks. A coefficient a stored brick leaves
    /// out takes the side of a stored coefficient next to it, passed on from
    /// neighbour to neighbour (breadth first, across bricks). Then a brick that
    /// is not stored takes the side of the face layer of a stored brick next
    /// to it, faces all of one side first, then by the side of most of a
    /// face's coefficients, and passes it on to its own unstored neighbours; a
    /// store without bricks is all outside.
    pub(crate) fn new(coefficients: &CoefficientBricks) -> Result<Self, FieldError> {
        let extent = coefficients.brick_extent();
        let len = extent.iter().map(|&n| u64::from(n)).product::<u64>();
        // An entry and a flag per brick (and the queue's at most one per brick).
        check_available(|| format!("the side table of {len} bricks"), len.saturating_mul(5 + 12))?;
        let len = usize::try_from(len).map_err(|_| FieldError::bad_parameter("bricks", format!("{len}")))?;
        let mut sides = Self {
            extent,
            entries: vec![OUTSIDE; len],
            partial: HashMap::new(),
            uniform: (0..coefficients.brick_count())
                .map(|slot| uniform_side(coefficients.slot_values(slot)))
                .collect(),
        };
        let mut known = vec![false; len];
        for (slot, &coord) in coefficients.brick_coords().iter().enumerate() {
            let at = index(extent, coord);
            sides.entries[at] = slot as u32;
            known[at] = true;
        }
        sides.fill_partial_bricks(coefficients);
        for unanimous in [true, false] {
            let queue = sides.seed_bricks(coefficients, &mut known, unanimous);
            sides.spread_bricks(queue, &mut known);
        }
        Ok(sides)
    }

    /// Gives each unknown brick next to a stored one the side of that brick's
    /// face towards it (only faces of one sign where `unanimous`).
    fn seed_bricks(
        &mut self,
        coefficients: &CoefficientBricks,
        known: &mut [bool],
        unanimous: bool,
    ) -> VecDeque<[u32; 3]> {
        let mut queue = VecDeque::new();
        for (slot, &coord) in coefficients.brick_coords().iter().enumerate() {
            let values = coefficients.slot_values(slot);
            let filled = self.partial.get(&(slot as u32)).map(|s| &**s);
            for (axis, up) in FACES {
                let Some(next) = neighbour(self.extent, coord, axis, up) else {
                    continue;
                };
                let at = index(self.extent, next);
                if known[at] {
                    continue;
                }
                if let Some(inside) = face_side(values, filled, axis, up, unanimous) {
                    self.entries[at] = if inside { INSIDE } else { OUTSIDE };
                    known[at] = true;
                    queue.push_back(next);
                }
            }
        }
        queue
    }

    /// Passes each seeded brick's side on to its unknown neighbours.
    fn spread_bricks(&mut self, mut queue: VecDeque<[u32; 3]>, known: &mut [bool]) {
        while let Some(coord) = queue.pop_front() {
            let side = self.entries[index(self.extent, coord)];
            for (axis, up) in FACES {
                let Some(next) = neighbour(self.extent, coord, axis, up) else {
                    continue;
                };
                let at = index(self.extent, next);
                if !known[at] {
                    self.entries[at] = side;
                    known[at] = true;
                    queue.push_back(next);
                }
            }
        }
    }

    /// The sides of the coefficients that stored bricks leave out, from their
    /// stored neighbours outwards (across bricks), breadth first.
    fn fill_partial_bricks(&mut self, coefficients: &CoefficientBricks) {
        let limit = coefficients.extent();
        let e = BRICK_EDGE_COEFFICIENTS as u32;
        let mut queue = VecDeque::new();
        for (slot, &coord) in coefficients.brick_coords().iter().enumerate() {
            let values = coefficients.slot_values(slot);
            let mut sides = Box::new([SIDE_UNKNOWN; BRICK_LEN]);
            let mut holes = false;
            for (m, v) in values.iter().enumerate() {
                let a = [0, 1, 2].map(|d| coord[d] * e + [m / 64, m / 8 % 8, m % 8][d] as u32);
                if !v.is_nan() {
                    sides[m] = SIDE_STORED;
                    continue;
                }
                if (0..3).any(|d| a[d] >= limit[d]) {
                    continue;
                }
                holes = true;
                let stored = neighbours(limit, a).find_map(|n| match self.coefficient(coefficients, n) {
                    Ok(w) if !w.is_nan() => Some(w >= 0.0),
                    _ => None,
                });
                if let Some(inside) = stored {
                    sides[m] = if inside { SIDE_INSIDE } else { SIDE_OUTSIDE };
                    queue.push_back(a);
                }
            }
            if holes {
                self.partial.insert(slot as u32, sides);
            }
        }
        while let Some(a) = queue.pop_front() {
            let side = self.partial_side(a).expect("queued coefficients have sides");
            for n in neighbours(limit, a).collect::<Vec<_>>() {
                if let Some(cell) = self.partial_slot_mut(n)
                    && *cell == SIDE_UNKNOWN
                {
                    *cell = side;
                    queue.push_back(n);
                }
            }
        }
    }

    /// The side entry of the left-out coefficient `a` of a stored brick.
    fn partial_slot_mut(&mut self, a: [u32; 3]) -> Option<&mut u8> {
        let b = BRICK_EDGE_COEFFICIENTS as u32;
        let slot = self.entries[index(self.extent, a.map(|v| v / b))];
        let sides = self.partial.get_mut(&slot)?;
        Some(&mut sides[local(a)])
    }

    fn partial_side(&self, a: [u32; 3]) -> Option<u8> {
        let b = BRICK_EDGE_COEFFICIENTS as u32;
        let slot = self.entries[index(self.extent, a.map(|v| v / b))];
        self.partial.get(&slot).map(|sides| sides[local(a)])
    }

    /// The one side of the bricks holding the coefficients `lo..=hi` (storage
    /// indices, in range), where none of them is stored and all lie on it.
    pub(crate) fn side_of(&self, lo: [u32; 3], hi: [u32; 3]) -> Option<bool> {
        let b = BRICK_EDGE_COEFFICIENTS as u32;
        let (lo, hi) = (lo.map(|v| v / b), hi.map(|v| v / b));
        let first = self.brick_side(lo)?;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    if self.brick_side([x, y, z]) != Some(first) {
                        return None;
                    }
                }
            }
        }
        Some(first)
    }

    /// The one side of every coefficient of brick `coord`: an unstored
    /// brick's, or a stored one's whose coefficients are all stored and on
    /// one side (the basis is positive, so f is on it too).
    fn brick_side(&self, coord: [u32; 3]) -> Option<bool> {
        match self.entries[index(self.extent, coord)] {
            INSIDE => Some(true),
            OUTSIDE => Some(false),
            slot => match self.uniform[slot as usize] {
                SIDE_INSIDE => Some(true),
                SIDE_OUTSIDE => Some(false),
                _ => None,
            },
        }
    }

    /// The coefficient at storage index `a` (in range), or `Err(inside)` where
    /// it is not stored: its brick's side, or in a stored brick its own
    /// (outside where no stored coefficient reaches it).
    pub(crate) fn coefficient(&self, coefficients: &CoefficientBricks, a: [u32; 3]) -> Result<f32, bool> {
        let b = BRICK_EDGE_COEFFICIENTS as u32;
        let entry = self.entries[index(self.extent, a.map(|v| v / b))];
        match entry {
            INSIDE => Err(true),
            OUTSIDE => Err(false),
            slot => {
                let v = coefficients.slot_values(slot as usize)[local(a)];
                if !v.is_nan() {
                    return Ok(v);
                }
                match self.partial.get(&slot) {
                    Some(sides) => Err(sides[local(a)] == SIDE_INSIDE),
                    // While the partial sides are being found.
                    None => Ok(v),
                }
            }
        }
    }
}

/// The side all of a stored brick's `values` share (`SIDE_INSIDE` at >= 0),
/// or `SIDE_UNKNOWN` where they do not or some are not stored.
fn uniform_side(values: &[f32]) -> u8 {
    if values.iter().all(|&v| v >= 0.0) {
        SIDE_INSIDE
    } else if values.iter().all(|&v| v < 0.0) {
        SIDE_OUTSIDE
    } else {
        SIDE_UNKNOWN
    }
}

/// Where coefficient `a` sits in its brick.
fn local(a: [u32; 3]) -> usize {
    let b = BRICK_EDGE_COEFFICIENTS;
    let [x, y, z] = a.map(|v| v as usize % b);
    (x * b + y) * b + z
}

/// The six neighbours of coefficient `a` within `limit`.
fn neighbours(limit: [u32; 3], a: [u32; 3]) -> impl Iterator<Item = [u32; 3]> {
    FACES
        .into_iter()
        .filter_map(move |(axis, up)| neighbour(limit, a, axis, up))
}

/// The six faces of a brick: (axis, towards +axis).
const FACES: [(usize, bool); 6] = [(0, false), (0, true), (1, false), (1, true), (2, false), (2, true)];

fn index(extent: [u32; 3], b: [u32; 3]) -> usize {
    (b[2] as usize * extent[1] as usize + b[1] as usize) * extent[0] as usize + b[0] as usize
}

/// The neighbour of `b` along `axis` (towards + where `up`) within `extent`.
fn neighbour(extent: [u32; 3], b: [u32; 3], axis: usize, up: bool) -> Option<[u32; 3]> {
    let mut next = b;
    next[axis] = if up {
        b[axis].checked_add(1)?
    } else {
        b[axis].checked_sub(1)?
    };
    (next[axis] < extent[axis]).then_some(next)
}

/// The side of most of a stored brick's coefficients on its face (axis, up):
/// each stored one's sign, each left-out one's side found (`filled`); `None`
/// where none is known there, or where `unanimous` and they differ.
fn face_side(values: &[f32], filled: Option<&[u8; BRICK_LEN]>, axis: usize, up: bool, unanimous: bool) -> Option<bool> {
    let e = BRICK_EDGE_COEFFICIENTS;
    let layer = if up { e - 1 } else { 0 };
    let (mut inside, mut outside) = (0u32, 0u32);
    for m in 0..e * e {
        let (p, q) = (m / e, m % e);
        let at = match axis {
            0 => [layer, p, q],
            1 => [p, layer, q],
            _ => [p, q, layer],
        };
        let n = (at[0] * e + at[1]) * e + at[2];
        let side = match (values[n], filled.map(|f| f[n])) {
            (v, _) if !v.is_nan() => Some(v >= 0.0),
            (_, Some(SIDE_INSIDE)) => Some(true),
            (_, Some(SIDE_OUTSIDE)) => Some(false),
            _ => None,
        };
        match side {
            Some(true) => inside += 1,
            Some(false) => outside += 1,
            None => {}
        }
    }
    if inside + outside == 0 || (unanimous && inside > 0 && outside > 0) {
        return None;
    }
    Some(inside >= outside)
}

#[cfg(test)]
mod tests {
    use crate::{Closure, CoefficientBricks, NoProgress, Scene, Spline, fit_scene};
    use glam::DVec3;

    /// The band-limited ball and holey sphere: every point of a lattice
    /// through the domain is on the side of its closed form, except within a
    /// cell of the surface, where the fit's own zero set decides; most of the
    /// points lie where no coefficients are stored.
    /// The ball's bricks with every coefficient farther than two cells from
    /// the surface left out, as a points fit stores them.
    fn ball_with_holes() -> Spline {
        let spline = fit_scene(Scene::Sphere, 64, &NoProgress).unwrap();
        let h = spline.grid().h.max_element();
        let mut store = CoefficientBricks::new(spline.coefficients().extent());
        for &coord in spline.coefficients().brick_coords() {
            let values: Vec<f32> = spline
                .coefficients()
                .brick(coord)
                .unwrap()
                .iter()
                .map(|&v| if f64::from(v).abs() > 2.0 * h { f32::NAN } else { v })
                .collect();
            store.insert_brick(coord, &values);
        }
        Spline::new(*spline.grid(), store).unwrap()
    }

    #[test]
    fn every_point_is_on_its_closed_forms_side_also_beyond_the_band() {
        let cases = [
            (Scene::Sphere, fit_scene(Scene::Sphere, 64, &NoProgress).unwrap()),
            (
                Scene::HoleySphere,
                fit_scene(Scene::HoleySphere, 64, &NoProgress).unwrap(),
            ),
            (Scene::Sphere, ball_with_holes()),
        ];
        for (scene, spline) in cases {
            let cell = spline.grid().h.max_element();
            let (mut checked, mut unstored) = (0, 0);
            for i in 0..=40 {
                for j in 0..=40 {
                    for k in 0..=40 {
                        let x = DVec3::new(f64::from(i), f64::from(j), f64::from(k)) / 20.0 - 1.0;
                        let f = scene.eval(x);
                        let inside = spline.is_inside(x).expect("in the domain");
                        unstored += usize::from(spline.eval(x).is_none());
                        if f.abs() > cell {
                            assert_eq!(inside, f > 0.0, "{scene:?} at {x}: f = {f}");
                            checked += 1;
                        }
                    }
                }
            }
            assert!(
                checked > 60_000 && unstored > 10_000,
                "{checked} checked, {unstored} unstored"
            );
            assert_eq!(spline.is_inside(DVec3::splat(1.5)), None);
        }
    }
}
