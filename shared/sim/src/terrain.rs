//! The terrain of docs/model.md §Simulated world: a polyline in the sagittal plane made of the
//! floor (z = 0), a staircase ending in a 2 m landing, and box obstacles resting on whatever
//! is under them. There is one terrain per side (the left legs 0, 2 and the right legs 1, 3
//! each meet their own side's obstacles) and one for the body, the union of both.
//!
//! Every surface here is horizontal or vertical, so the terrain is a height field `h(x)` with
//! jumps: horizontal pieces, vertical faces at the jumps (risers, obstacle sides, the back of
//! the landing), and convex corners at the top of each face (stair nosings, obstacle edges).
//! A point meets each piece or face whose interior its closest point lies on, and a corner
//! only from inside the corner's own region (beyond the piece and above the face). So a toe in
//! the concave corner at the foot of a riser is pushed by both the floor and the riser, while
//! one on a nosing is pushed once, by the corner: no double counting.
//!
//! An obstacle rests on the highest surface under its span; where it overhangs a lower tread
//! the space under it counts as solid (a height field has no overhangs). That changes nothing
//! a toe coming from the front can reach.

use crate::scenario::{ObstacleSpec, Side, StairsSpec, WorldSpec};
use proprio_model::Vec2;

/// Depth of the landing at the top of the stairs, m.
pub const LANDING_DEPTH: f64 = 2.0;
/// The terrain spans this far either way (m); beyond, the end pieces continue.
const X_FAR: f64 = 1.0e3;
/// A point further than this behind a face (inside the solid) is not pushed by it, m: such a
/// point is below the surface and the piece above it pushes it out. Keeps faces from reaching
/// through a whole step.
const FACE_REACH: f64 = 0.03;

/// What a toe or the body touches (truth, not sensed). Its serde form is the variant's name
/// (`"Floor"`, `{"Riser": 3}`, …: the truth log, the board's report); its text
/// ([`Display`](std::fmt::Display), parsed back by [`FromStr`](std::str::FromStr)) is in words
/// (`floor`, `riser 3`, `edge 3`, `tread 3`, `landing`, `obstacle 0`, `none`), as
/// `summary.json` writes it.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub enum ContactKind {
    /// Nothing.
    #[default]
    None,
    /// The floor, before the stairs or behind the landing.
    Floor,
    /// The front face of step n (1-based; step 1 rises from the floor).
    Riser(u32),
    /// The nosing of step n: the corner between riser n and tread n.
    Edge(u32),
    /// The top of step n, for n below the stairs' count.
    Tread(u32),
    /// The top of the last step (2 m deep) and its back.
    Landing,
    /// Obstacle k (index into the scenario's list): top, sides or edges.
    Obstacle(u32),
}

impl ContactKind {
    /// Whether anything is touched.
    pub fn is_contact(self) -> bool {
        self != ContactKind::None
    }

    /// The feature's word (`riser` for `Riser(3)`) and number, if it has one.
    fn parts(self) -> (&'static str, Option<u32>) {
        match self {
            ContactKind::None => ("none", None),
            ContactKind::Floor => ("floor", None),
            ContactKind::Riser(n) => ("riser", Some(n)),
            ContactKind::Edge(n) => ("edge", Some(n)),
            ContactKind::Tread(n) => ("tread", Some(n)),
            ContactKind::Landing => ("landing", None),
            ContactKind::Obstacle(k) => ("obstacle", Some(k)),
        }
    }
}

impl std::fmt::Display for ContactKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.parts() {
            (word, Some(n)) => write!(f, "{word} {n}"),
            (word, None) => f.write_str(word),
        }
    }
}

/// A text that is not a [`ContactKind`] in words.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "`{0}` is not a contact (allowed: none, floor, landing, riser N, edge N, tread N, obstacle K)"
)]
pub struct ParseContactError(pub String);

impl std::str::FromStr for ContactKind {
    type Err = ParseContactError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || ParseContactError(s.to_owned());
        let (word, n) = match s.split_once(' ') {
            Some((word, n)) => (word, Some(n.parse::<u32>().map_err(|_| bad())?)),
            None => (s, None),
        };
        Ok(match (word, n) {
            ("none", None) => ContactKind::None,
            ("floor", None) => ContactKind::Floor,
            ("landing", None) => ContactKind::Landing,
            ("riser", Some(n)) => ContactKind::Riser(n),
            ("edge", Some(n)) => ContactKind::Edge(n),
            ("tread", Some(n)) => ContactKind::Tread(n),
            ("obstacle", Some(k)) => ContactKind::Obstacle(k),
            _ => return Err(bad()),
        })
    }
}

/// One surface feature a point is pressed against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touch {
    /// Penetration of the point's circle into the surface, m (> 0).
    pub depth: f64,
    /// Unit normal out of the surface (world frame).
    pub normal: Vec2,
    pub kind: ContactKind,
}

/// Most features one point can meet at once: two pieces at a boundary, faces and a corner.
pub const MAX_TOUCHES: usize = 6;

/// The features a point meets, without allocation.
#[derive(Debug, Clone, Copy)]
pub struct Touches {
    items: [Touch; MAX_TOUCHES],
    len: usize,
}

impl Default for Touches {
    fn default() -> Self {
        Self {
            items: [Touch { depth: 0.0, normal: Vec2::zeros(), kind: ContactKind::None };
                MAX_TOUCHES],
            len: 0,
        }
    }
}

impl Touches {
    fn push(&mut self, t: Touch) {
        // Geometry bounds the count; keep the deepest if it ever did not.
        if self.len < MAX_TOUCHES {
            self.items[self.len] = t;
            self.len += 1;
        } else if let Some(shallow) =
            self.items.iter_mut().min_by(|a, b| a.depth.total_cmp(&b.depth))
        {
            if t.depth > shallow.depth {
                *shallow = t;
            }
        }
    }

    pub fn as_slice(&self) -> &[Touch] {
        &self.items[..self.len]
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// A horizontal piece `[x0, x1]` at height `z`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    x0: f64,
    x1: f64,
    z: f64,
    kind: ContactKind,
}

/// A vertical face at `x` from `z0` to `z1`, facing `nx` (−1: faces the robot coming from −x).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Face {
    x: f64,
    z0: f64,
    z1: f64,
    /// Whether `z1` belongs to this face (the top sub-face of a jump); a jump split between a
    /// riser and an obstacle standing on it shares the split height only once.
    closed_top: bool,
    nx: f64,
    kind: ContactKind,
}

/// A convex corner at `(x, z)` whose low side lies toward `low` (−1: toward −x).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Corner {
    x: f64,
    z: f64,
    low: f64,
    kind: ContactKind,
}

/// One interval between consecutive jumps while building.
#[derive(Debug, Clone, Copy)]
struct Cell {
    x0: f64,
    x1: f64,
    z: f64,
    kind: ContactKind,
    base_z: f64,
    base_kind: ContactKind,
}

/// A height-field terrain for one side (or the union).
#[derive(Debug, Clone, PartialEq)]
pub struct Terrain {
    pieces: Vec<Piece>,
    faces: Vec<Face>,
    corners: Vec<Corner>,
}

/// The staircase without obstacles: height and kind at `x` (right-continuous).
#[derive(Debug, Clone, Copy)]
struct Base {
    stairs: Option<StairsSpec>,
}

impl Base {
    fn at(&self, x: f64) -> (f64, ContactKind) {
        let Some(s) = self.stairs else {
            return (0.0, ContactKind::Floor);
        };
        if x < s.start_x {
            return (0.0, ContactKind::Floor);
        }
        let top = s.start_x + f64::from(s.count - 1) * s.run;
        if x >= top + LANDING_DEPTH {
            return (0.0, ContactKind::Floor);
        }
        if x >= top {
            return (f64::from(s.count) * s.rise, ContactKind::Landing);
        }
        // Step n covers [start + (n−1)·run, start + n·run); clamp against rounding.
        let n = (((x - s.start_x) / s.run).floor() as u32 + 1).min(s.count - 1).max(1);
        (f64::from(n) * s.rise, ContactKind::Tread(n))
    }

    /// The x of every jump of the staircase.
    fn breaks(&self) -> impl Iterator<Item = f64> + '_ {
        self.stairs.iter().flat_map(|s| {
            let top = s.start_x + f64::from(s.count - 1) * s.run;
            (0..s.count)
                .map(move |i| s.start_x + f64::from(i) * s.run)
                .chain(std::iter::once(top + LANDING_DEPTH))
        })
    }

    /// The highest surface under `[x0, x1)`: what a box spanning it rests on.
    fn rest(&self, x0: f64, x1: f64) -> (f64, ContactKind) {
        self.breaks().filter(|&b| b > x0 && b < x1).map(|b| self.at(b)).fold(self.at(x0), |a, b| {
            if b.0 > a.0 {
                b
            } else {
                a
            }
        })
    }

    /// The step number a base kind belongs to.
    fn step_of(&self, kind: ContactKind) -> Option<u32> {
        match kind {
            ContactKind::Tread(n) => Some(n),
            ContactKind::Landing => self.stairs.map(|s| s.count),
            _ => None,
        }
    }
}

/// The step an obstacle rests on (0: the floor), for counting the stairs climbed by a foot
/// standing on it.
pub fn obstacle_step(stairs: Option<StairsSpec>, o: &ObstacleSpec) -> u32 {
    let base = Base { stairs };
    base.step_of(base.rest(o.x, o.x + o.length).1).unwrap_or(0)
}

/// Which obstacles a terrain holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TerrainFor {
    /// The left legs: obstacles on the left or both sides.
    Left,
    /// The right legs: obstacles on the right or both sides.
    Right,
    /// The body, which spans both sides: every obstacle.
    Body,
}

impl TerrainFor {
    /// The terrain leg `leg` meets (0 FL, 1 FR, 2 RL, 3 RR).
    pub fn of_leg(leg: usize) -> Self {
        if leg.is_multiple_of(2) {
            TerrainFor::Left
        } else {
            TerrainFor::Right
        }
    }

    fn holds(self, side: Side) -> bool {
        matches!(
            (self, side),
            (TerrainFor::Body, _)
                | (_, Side::Both)
                | (TerrainFor::Left, Side::Left)
                | (TerrainFor::Right, Side::Right)
        )
    }
}

impl Terrain {
    /// Builds the terrain of `world` as seen by `who`.
    pub fn new(world: &WorldSpec, who: TerrainFor) -> Self {
        let base = Base { stairs: world.stairs };
        // Obstacles with their index, the top of each resting on the highest base under it.
        let obstacles: Vec<(u32, ObstacleSpec, f64)> = world
            .obstacles
            .iter()
            .enumerate()
            .filter(|(_, o)| who.holds(o.side))
            .map(|(k, o)| {
                let (rest, _) = base.rest(o.x, o.x + o.length);
                (k as u32, *o, rest + o.height)
            })
            .collect();

        let mut breaks: Vec<f64> = base
            .breaks()
            .chain(obstacles.iter().flat_map(|(_, o, _)| [o.x, o.x + o.length]))
            .chain([-X_FAR, X_FAR])
            .filter(|x| (-X_FAR..=X_FAR).contains(x))
            .collect();
        breaks.sort_by(f64::total_cmp);
        breaks.dedup_by(|a, b| (*a - *b).abs() < 1e-9);

        // Each interval between breaks: final height and kind, and the staircase under it.
        let cells: Vec<Cell> = breaks
            .windows(2)
            .map(|w| {
                let mid = 0.5 * (w[0] + w[1]);
                let (base_z, base_kind) = base.at(mid);
                let top = obstacles
                    .iter()
                    .filter(|(_, o, _)| o.x <= mid && mid < o.x + o.length)
                    .max_by(|a, b| a.2.total_cmp(&b.2));
                let (z, kind) = match top {
                    Some(&(k, _, zt)) if zt > base_z => (zt, ContactKind::Obstacle(k)),
                    _ => (base_z, base_kind),
                };
                Cell { x0: w[0], x1: w[1], z, kind, base_z, base_kind }
            })
            .collect();

        let mut faces = Vec::new();
        let mut corners = Vec::new();
        for pair in cells.windows(2) {
            let (l, r) = (&pair[0], &pair[1]);
            if l.z == r.z {
                continue;
            }
            let x = l.x1;
            let up = r.z > l.z;
            let (lo, hi) = if up { (l.z, r.z) } else { (r.z, l.z) };
            let high = if up { r } else { l };
            let nx = if up { -1.0 } else { 1.0 };
            // The staircase's own face at this x, if it jumps here: a riser going up, the back
            // of the landing going down.
            let base_kind = if l.base_z == r.base_z {
                ContactKind::Floor
            } else if r.base_z > l.base_z {
                base.step_of(r.base_kind).map_or(ContactKind::Floor, ContactKind::Riser)
            } else {
                ContactKind::Landing
            };
            let mut face = |z0: f64, z1: f64, closed_top: bool, kind: ContactKind| {
                faces.push(Face { x, z0, z1, closed_top, nx, kind })
            };
            let top_kind = if let ContactKind::Obstacle(_) = high.kind {
                // An obstacle standing flush on a riser's top: the riser below, the box above.
                let split = high.base_z.clamp(lo, hi);
                if split > lo {
                    face(lo, split, false, base_kind);
                }
                face(split, hi, true, high.kind);
                high.kind
            } else {
                face(lo, hi, true, base_kind);
                base_kind
            };
            let corner_kind = match top_kind {
                ContactKind::Riser(n) => ContactKind::Edge(n),
                other => other,
            };
            corners.push(Corner { x, z: hi, low: nx, kind: corner_kind });
        }

        let mut pieces: Vec<Piece> = Vec::with_capacity(cells.len());
        for c in &cells {
            match pieces.last_mut() {
                Some(p) if p.z == c.z && p.kind == c.kind => p.x1 = c.x1,
                _ => pieces.push(Piece { x0: c.x0, x1: c.x1, z: c.z, kind: c.kind }),
            }
        }
        Self { pieces, faces, corners }
    }

    /// Surface height at `x` (right-continuous at jumps), m.
    pub fn height_at(&self, x: f64) -> f64 {
        self.piece_at(x).map_or(0.0, |p| p.z)
    }

    /// Kind of the horizontal surface at `x`.
    pub fn kind_at(&self, x: f64) -> ContactKind {
        self.piece_at(x).map_or(ContactKind::Floor, |p| p.kind)
    }

    /// Highest surface over `[x0, x1]`, m.
    pub fn max_height_between(&self, x0: f64, x1: f64) -> f64 {
        let first = self.pieces.partition_point(|p| p.x1 < x0);
        self.pieces[first..]
            .iter()
            .take_while(|p| p.x0 <= x1)
            .map(|p| p.z)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    fn piece_at(&self, x: f64) -> Option<&Piece> {
        let i = self.pieces.partition_point(|p| p.x1 <= x);
        self.pieces.get(i.min(self.pieces.len().saturating_sub(1)))
    }

    /// The features a circle of `radius` centred at `c` (world) presses into; `radius` 0 for a
    /// point. Allocation-free.
    pub fn touches(&self, c: Vec2, radius: f64) -> Touches {
        let mut out = Touches::default();
        // Pieces whose closed span holds c.x: one, or two at a boundary.
        let first = self.pieces.partition_point(|p| p.x1 < c.x);
        for p in self.pieces[first..].iter().take_while(|p| p.x0 <= c.x) {
            let sd = c.y - p.z;
            if sd < radius {
                out.push(Touch { depth: radius - sd, normal: Vec2::new(0.0, 1.0), kind: p.kind });
            }
        }
        let reach = radius.max(FACE_REACH);
        let first = self.faces.partition_point(|f| f.x < c.x - reach);
        for f in self.faces[first..].iter().take_while(|f| f.x <= c.x + reach) {
            let within = c.y >= f.z0 && (c.y < f.z1 || (f.closed_top && c.y == f.z1));
            let sd = f.nx * (c.x - f.x);
            if within && sd < radius && sd > -FACE_REACH {
                out.push(Touch { depth: radius - sd, normal: Vec2::new(f.nx, 0.0), kind: f.kind });
            }
        }
        if radius > 0.0 {
            let first = self.corners.partition_point(|k| k.x < c.x - radius);
            for k in self.corners[first..].iter().take_while(|k| k.x <= c.x + radius) {
                let d = c - Vec2::new(k.x, k.z);
                let in_region = d.x * k.low > 0.0 && d.y > 0.0;
                let dist = d.norm();
                if in_region && dist < radius {
                    out.push(Touch { depth: radius - dist, normal: d / dist, kind: k.kind });
                }
            }
        }
        out
    }

    /// Convex corners with x in `[x0, x1]`, as (position, kind): what could poke into the
    /// body's outline between its sampled points.
    pub fn corners_between(
        &self,
        x0: f64,
        x1: f64,
    ) -> impl Iterator<Item = (Vec2, ContactKind)> + '_ {
        let first = self.corners.partition_point(|k| k.x < x0);
        self.corners[first..]
            .iter()
            .take_while(move |k| k.x <= x1)
            .map(|k| (Vec2::new(k.x, k.z), k.kind))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stairs_world() -> WorldSpec {
        WorldSpec {
            stairs: Some(StairsSpec { start_x: 1.0, rise: 0.15, run: 0.26, count: 3 }),
            ..WorldSpec::default()
        }
    }

    #[test]
    fn staircase_heights_and_kinds() {
        let t = Terrain::new(&stairs_world(), TerrainFor::Left);
        assert_eq!(t.height_at(0.5), 0.0);
        assert_eq!(t.kind_at(0.5), ContactKind::Floor);
        assert_eq!(t.height_at(1.1), 0.15);
        assert_eq!(t.kind_at(1.1), ContactKind::Tread(1));
        assert_eq!(t.kind_at(1.3), ContactKind::Tread(2));
        assert!((t.height_at(1.6) - 0.45).abs() < 1e-12);
        assert_eq!(t.kind_at(1.6), ContactKind::Landing);
        assert_eq!(t.kind_at(1.52 + 2.1), ContactKind::Floor);
    }

    #[test]
    fn concave_corner_pushes_twice_convex_once() {
        let t = Terrain::new(&stairs_world(), TerrainFor::Left);
        // Foot of riser 1, pressed into floor and riser by 1 mm each.
        let foot = t.touches(Vec2::new(1.0 - 0.009, 0.009), 0.01);
        let kinds: Vec<_> = foot.as_slice().iter().map(|t| t.kind).collect();
        assert_eq!(kinds, vec![ContactKind::Floor, ContactKind::Riser(1)]);
        // On the nosing diagonal: only the corner.
        let nose = t.touches(Vec2::new(1.0 - 0.006, 0.156), 0.01);
        let kinds: Vec<_> = nose.as_slice().iter().map(|t| t.kind).collect();
        assert_eq!(kinds, vec![ContactKind::Edge(1)]);
        // Just on the tread: only the tread.
        let tread = t.touches(Vec2::new(1.001, 0.159), 0.01);
        let kinds: Vec<_> = tread.as_slice().iter().map(|t| t.kind).collect();
        assert_eq!(kinds, vec![ContactKind::Tread(1)]);
    }

    #[test]
    fn obstacle_rests_on_the_tread_and_splits_the_face() {
        let mut w = stairs_world();
        w.obstacles.push(ObstacleSpec { x: 1.26, height: 0.05, length: 0.1, side: Side::Right });
        let right = Terrain::new(&w, TerrainFor::Right);
        let left = Terrain::new(&w, TerrainFor::Left);
        assert!((right.height_at(1.3) - 0.35).abs() < 1e-12);
        assert_eq!(right.kind_at(1.3), ContactKind::Obstacle(0));
        assert_eq!(left.kind_at(1.3), ContactKind::Tread(2));
        // The obstacle's front coincides with riser 2: lower part riser, upper part obstacle.
        let low = right.touches(Vec2::new(1.26 - 0.009, 0.2), 0.01);
        assert_eq!(low.as_slice()[0].kind, ContactKind::Riser(2));
        let high = right.touches(Vec2::new(1.26 - 0.009, 0.33), 0.01);
        assert_eq!(high.as_slice()[0].kind, ContactKind::Obstacle(0));
        let body = Terrain::new(&w, TerrainFor::Body);
        assert_eq!(body.kind_at(1.3), ContactKind::Obstacle(0));
    }
}
