//! The ground the robot runs on: the floor `z = 0` plus static boxes.
//!
//! Every terrain is built as boxes, the same in both engines (bullet.md and
//! mujoco.md: boxes are exact for tiles, steps and ramps and match one for
//! one). The robot starts at the origin facing +x; a terrain begins
//! `start_m` ahead of it and lies in a strip `width_m` wide about the x
//! axis. A terrain that begins by going down raises the start instead: the
//! robot then starts on a raised strip and [`Terrain::height_at`] tells the
//! sim where to put it.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{rngs::StdRng, Rng, SeedableRng};
use serde::Deserialize;
use std::path::Path;

/// How far each box reaches below the lowest surface it carries, m: deep enough
/// that no foot or shin reaches its underside.
const BOX_DEPTH_M: f64 = 0.2;
/// The level ground the robot needs at its start, m: half the A1's length and more.
const MIN_START_M: f64 = 0.5;
/// The most boxes a terrain may have (a rough strip of 0.2 m tiles, 4 m by 60 m,
/// has 6000): MuJoCo and Bullet both step slower with every box.
const MAX_BOXES: usize = 20_000;

/// The kinds of terrain (`[sim.terrain] kind`).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum TerrainKind {
    /// The floor alone.
    Flat,
    /// Square tiles of random height in [0, height_m].
    Rough,
    /// `count` steps of `height_m` up (down if negative), a top `tread_m` long, and as many back.
    Steps,
    /// A ramp of `angle_deg` (down if negative) for `length_m`, then level.
    Slope,
    /// Cell heights from a file: one row of numbers per line along +x, columns across y.
    Heightfield,
}

/// `[sim.terrain]` of config/bound.toml: each kind reads the keys it names.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TerrainSpec {
    pub kind: TerrainKind,
    /// Distance from the start (the origin) to the terrain's first edge along +x, m.
    pub start_m: f64,
    /// Rough: the strip's length; slope: the ramp's length, m.
    pub length_m: f64,
    /// Width of the strip about the x axis, m (rough, steps, slope).
    pub width_m: f64,
    /// Rough: the highest tile; steps: the rise of each step (negative: down first), m.
    pub height_m: f64,
    /// Rough: a tile's edge; heightfield: a cell's edge, m.
    pub tile_m: f64,
    /// Rough: the random draw of the tile heights.
    pub seed: u64,
    /// Steps: how many steps up (then as many down).
    pub count: u32,
    /// Steps: the length of each step's top and of the top landing, m.
    pub tread_m: f64,
    /// Slope: the ramp's angle, degrees (negative: downhill).
    pub angle_deg: f64,
    /// Heightfield: the file of cell heights (m, >= 0), read relative to the working directory.
    pub file: String,
}

/// The `[sim.terrain]` overlay of a command-line terrain: `KIND[,KEY=VALUE...]`, e.g.
/// `rough,height_m=0.04,seed=3` or `heightfield,file=ground.txt,tile_m=0.1` (keys as in
/// `[sim.terrain]`; a value that is not a number is taken as text).
pub fn overlay_from_arg(arg: &str) -> Result<String, TerrainError> {
    let mut parts = arg.split(',').map(str::trim);
    let kind = parts.next().unwrap_or_default();
    if !["flat", "rough", "steps", "slope", "heightfield"].contains(&kind) {
        return Err(bad(format!(
            "'{kind}' is not a terrain: use flat, rough, steps, slope or heightfield, then ,KEY=VALUE"
        )));
    }
    let mut toml = format!("[sim.terrain]\nkind = \"{kind}\"\n");
    for part in parts.filter(|p| !p.is_empty()) {
        let Some((key, value)) = part.split_once('=') else {
            return Err(bad(format!("'{part}' should be KEY=VALUE, e.g. height_m=0.03")));
        };
        let (key, value) = (key.trim(), value.trim());
        let number = value.parse::<f64>().is_ok();
        let value = if number { value.to_string() } else { format!("{value:?}") };
        toml.push_str(&format!("{key} = {value}\n"));
    }
    Ok(toml)
}

/// One static box of ground: its frame (centre, and a tilt about +y for ramps) and half extents.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundBox {
    pub pose_world: Isometry3<f64>,
    pub half_m: Vector3<f64>,
}

impl GroundBox {
    /// A level box whose top is at `top_m`, over x in [x0, x1] and y in [y0, y1].
    fn level(x: (f64, f64), y: (f64, f64), top_m: f64, floor_m: f64) -> GroundBox {
        let bottom = floor_m.min(top_m) - BOX_DEPTH_M;
        let centre = Vector3::new(0.5 * (x.0 + x.1), 0.5 * (y.0 + y.1), 0.5 * (top_m + bottom));
        GroundBox {
            pose_world: Isometry3::from_parts(Translation3::from(centre), UnitQuaternion::identity()),
            half_m: Vector3::new(0.5 * (x.1 - x.0), 0.5 * (y.1 - y.0), 0.5 * (top_m - bottom)),
        }
    }

    /// A ramp whose top face runs from height `h.0` at x `x.0` to `h.1` at `x.1`, `width_m` wide.
    fn ramp(x: (f64, f64), h: (f64, f64), width_m: f64) -> GroundBox {
        let rise = (h.1 - h.0).atan2(x.1 - x.0);
        let length = (x.1 - x.0).hypot(h.1 - h.0);
        // Rising along +x is a rotation about +y by minus the rise.
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -rise);
        let normal = rotation * Vector3::z();
        let top_centre = Vector3::new(0.5 * (x.0 + x.1), 0.0, 0.5 * (h.0 + h.1));
        let centre = top_centre - normal * (0.5 * BOX_DEPTH_M);
        GroundBox {
            pose_world: Isometry3::from_parts(Translation3::from(centre), rotation),
            half_m: Vector3::new(0.5 * length, 0.5 * width_m, 0.5 * BOX_DEPTH_M),
        }
    }

    /// Height of this box's top face above (x, y), if (x, y) is under it.
    pub fn top_at(&self, x: f64, y: f64) -> Option<f64> {
        let normal = self.pose_world.rotation * Vector3::z();
        if normal.z < 1e-6 {
            return None;
        }
        let top_point = self.pose_world * Point3::new(0.0, 0.0, self.half_m.z);
        let z = top_point.z - (normal.x * (x - top_point.x) + normal.y * (y - top_point.y)) / normal.z;
        let local = self.pose_world.inverse() * Point3::new(x, y, z);
        let inside = local.x.abs() <= self.half_m.x + 1e-9 && local.y.abs() <= self.half_m.y + 1e-9;
        inside.then_some(z)
    }
}

/// The ground: the floor and the boxes on it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Terrain {
    boxes: Vec<GroundBox>,
    index: BoxIndex,
}

/// Edge of a cell of the box index, m.
const INDEX_CELL_M: f64 = 0.5;

/// Which boxes reach over each square cell of the x-y plane, so a height look-up
/// reads a few boxes, not thousands (rough tiles; the sim asks every tick).
#[derive(Debug, Clone, PartialEq, Default)]
struct BoxIndex {
    origin_m: [f64; 2],
    cells: [usize; 2],
    boxes_in_cell: Vec<Vec<u32>>,
}

impl BoxIndex {
    fn new(boxes: &[GroundBox]) -> BoxIndex {
        if boxes.is_empty() {
            return BoxIndex::default();
        }
        let extents: Vec<[f64; 4]> = boxes.iter().map(footprint).collect();
        let lo = [
            extents.iter().map(|e| e[0]).fold(f64::MAX, f64::min),
            extents.iter().map(|e| e[1]).fold(f64::MAX, f64::min),
        ];
        let hi = [
            extents.iter().map(|e| e[2]).fold(f64::MIN, f64::max),
            extents.iter().map(|e| e[3]).fold(f64::MIN, f64::max),
        ];
        let cells = [0, 1].map(|a| ((hi[a] - lo[a]) / INDEX_CELL_M).floor() as usize + 1);
        let mut index = BoxIndex { origin_m: lo, cells, boxes_in_cell: vec![Vec::new(); cells[0] * cells[1]] };
        for (k, e) in extents.iter().enumerate() {
            let (i0, j0) = index.cell_of(e[0], e[1]).expect("inside the index");
            let (i1, j1) = index.cell_of(e[2], e[3]).expect("inside the index");
            for i in i0..=i1 {
                for j in j0..=j1 {
                    index.boxes_in_cell[i * cells[1] + j].push(k as u32);
                }
            }
        }
        index
    }

    fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let i = ((x - self.origin_m[0]) / INDEX_CELL_M).floor();
        let j = ((y - self.origin_m[1]) / INDEX_CELL_M).floor();
        let inside = i >= 0.0 && j >= 0.0 && (i as usize) < self.cells[0] && (j as usize) < self.cells[1];
        inside.then_some((i as usize, j as usize))
    }

    /// The boxes that may reach over (x, y).
    fn near(&self, x: f64, y: f64) -> &[u32] {
        match self.cell_of(x, y) {
            Some((i, j)) => &self.boxes_in_cell[i * self.cells[1] + j],
            None => &[],
        }
    }
}

/// A box's reach over the x-y plane: x from, y from, x to, y to (m).
fn footprint(b: &GroundBox) -> [f64; 4] {
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for corner in 0..8 {
        let s = |bit: usize| if corner & (1 << bit) != 0 { 1.0 } else { -1.0 };
        let p = b.pose_world * Point3::new(s(0) * b.half_m.x, s(1) * b.half_m.y, s(2) * b.half_m.z);
        for (a, v) in [p.x, p.y].into_iter().enumerate() {
            lo[a] = lo[a].min(v);
            hi[a] = hi[a].max(v);
        }
    }
    [lo[0], lo[1], hi[0], hi[1]]
}

#[derive(Debug, thiserror::Error)]
#[error("[sim.terrain]: {0}")]
pub struct TerrainError(pub String);

fn bad(message: impl Into<String>) -> TerrainError {
    TerrainError(message.into())
}

impl Terrain {
    /// The floor alone.
    pub fn flat() -> Terrain {
        Terrain::default()
    }

    /// The terrain `spec` describes.
    pub fn build(spec: &TerrainSpec) -> Result<Terrain, TerrainError> {
        if spec.kind == TerrainKind::Flat {
            return Ok(Terrain::flat());
        }
        if !(spec.start_m >= MIN_START_M) {
            return Err(bad(format!(
                "start_m is {} m: the robot needs {MIN_START_M} m of level ground at its start",
                spec.start_m
            )));
        }
        let width_ok = spec.width_m > 0.0 && spec.width_m.is_finite();
        let terrain = match spec.kind {
            TerrainKind::Flat => unreachable!("returned above"),
            _ if !width_ok && spec.kind != TerrainKind::Heightfield => {
                return Err(bad(format!("width_m must be > 0, not {}", spec.width_m)))
            }
            TerrainKind::Rough => rough(spec)?,
            TerrainKind::Steps => steps(spec)?,
            TerrainKind::Slope => slope(spec)?,
            TerrainKind::Heightfield => heightfield(spec)?,
        };
        if terrain.boxes.len() > MAX_BOXES {
            return Err(bad(format!(
                "{} boxes is more than the engines step well ({MAX_BOXES}): use larger tiles or a shorter or narrower strip",
                terrain.boxes.len()
            )));
        }
        Ok(terrain)
    }

    /// The floor and these boxes.
    pub fn from_boxes(boxes: Vec<GroundBox>) -> Terrain {
        Terrain { index: BoxIndex::new(&boxes), boxes }
    }

    /// The boxes beside the floor.
    pub fn boxes(&self) -> &[GroundBox] {
        &self.boxes
    }

    /// Height of the ground at (x, y), m: the highest box top there, or the floor (0).
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        self.index.near(x, y).iter().filter_map(|&k| self.boxes[k as usize].top_at(x, y)).fold(0.0, f64::max)
    }

    /// Whether this is the floor alone.
    pub fn is_flat(&self) -> bool {
        self.boxes.is_empty()
    }
}

fn rough(spec: &TerrainSpec) -> Result<Terrain, TerrainError> {
    if !(spec.tile_m > 0.0 && spec.length_m > 0.0 && spec.height_m >= 0.0) {
        return Err(bad("rough needs tile_m > 0, length_m > 0 and height_m >= 0"));
    }
    let mut rng = StdRng::seed_from_u64(spec.seed);
    let (nx, ny) = ((spec.length_m / spec.tile_m).ceil() as usize, (spec.width_m / spec.tile_m).ceil() as usize);
    if nx * ny > MAX_BOXES {
        return Err(bad(format!("{nx} x {ny} tiles is more than {MAX_BOXES}: use larger tiles or a smaller strip")));
    }
    let y0 = -0.5 * ny as f64 * spec.tile_m;
    let mut boxes = Vec::with_capacity(nx * ny);
    for i in 0..nx {
        let x = spec.start_m + i as f64 * spec.tile_m;
        for j in 0..ny {
            let y = y0 + j as f64 * spec.tile_m;
            let top = rng.gen_range(0.0..=spec.height_m);
            boxes.push(GroundBox::level((x, x + spec.tile_m), (y, y + spec.tile_m), top, 0.0));
        }
    }
    Ok(Terrain::from_boxes(boxes))
}

/// Level pieces along x: (x from, x to, height); pieces at the floor need no box.
fn profile(pieces: &[(f64, f64, f64)], width_m: f64) -> Vec<GroundBox> {
    let y = (-0.5 * width_m, 0.5 * width_m);
    pieces.iter().filter(|p| p.2 != 0.0).map(|&(x0, x1, h)| GroundBox::level((x0, x1), y, h, 0.0)).collect()
}

/// How far a raised start reaches behind the robot, and the last level runs on, m.
const LEVEL_RUN_M: f64 = 200.0;

fn steps(spec: &TerrainSpec) -> Result<Terrain, TerrainError> {
    if !(spec.count >= 1 && spec.tread_m > 0.0 && spec.height_m != 0.0 && spec.height_m.is_finite()) {
        return Err(bad("steps needs count >= 1, tread_m > 0 and a height_m other than 0"));
    }
    let n = spec.count as usize;
    // Levels in units of the step's rise: 0, 1, .., n, .., 1, 0 (down first: shifted up by n).
    let (base, sign) = if spec.height_m > 0.0 { (0.0, 1.0) } else { (n as f64, -1.0) };
    let level = |k: usize| (base + sign * k as f64) * spec.height_m.abs();
    let mut pieces = vec![(-LEVEL_RUN_M, spec.start_m, level(0))];
    let mut x = spec.start_m;
    let ups = (1..=n).chain((1..n).rev()).chain(std::iter::once(0));
    for k in ups {
        let run = if k == 0 { LEVEL_RUN_M } else { spec.tread_m };
        pieces.push((x, x + run, level(k)));
        x += run;
    }
    Ok(Terrain::from_boxes(profile(&pieces, spec.width_m)))
}

fn slope(spec: &TerrainSpec) -> Result<Terrain, TerrainError> {
    if !(spec.angle_deg.abs() > 0.0 && spec.angle_deg.abs() < 45.0 && spec.length_m > 0.0) {
        return Err(bad("slope needs 0 < |angle_deg| < 45 and length_m > 0"));
    }
    let rise = spec.length_m * spec.angle_deg.to_radians().tan();
    let (h0, h1) = if rise > 0.0 { (0.0, rise) } else { (-rise, 0.0) };
    let x1 = spec.start_m + spec.length_m;
    let mut boxes = profile(&[(-LEVEL_RUN_M, spec.start_m, h0), (x1, x1 + LEVEL_RUN_M, h1)], spec.width_m);
    boxes.push(GroundBox::ramp((spec.start_m, x1), (h0, h1), spec.width_m));
    Ok(Terrain::from_boxes(boxes))
}

fn heightfield(spec: &TerrainSpec) -> Result<Terrain, TerrainError> {
    if !(spec.tile_m > 0.0) {
        return Err(bad("heightfield needs tile_m > 0 (the edge of a cell)"));
    }
    let path = Path::new(&spec.file);
    let text = std::fs::read_to_string(path).map_err(|e| {
        bad(format!("cannot read the heightfield file '{}': {e} (set [sim.terrain] file)", path.display()))
    })?;
    let rows = parse_heights(&text).map_err(|e| bad(format!("{}: {e}", path.display())))?;
    let ny = rows[0].len();
    let y0 = -0.5 * ny as f64 * spec.tile_m;
    let mut boxes = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        let x = spec.start_m + i as f64 * spec.tile_m;
        for (j, &h) in row.iter().enumerate() {
            if h > 0.0 {
                let y = y0 + j as f64 * spec.tile_m;
                boxes.push(GroundBox::level((x, x + spec.tile_m), (y, y + spec.tile_m), h, 0.0));
            }
        }
    }
    Ok(Terrain::from_boxes(boxes))
}

/// Rows of heights (m): numbers split by spaces, tabs or commas; `#` starts a comment.
fn parse_heights(text: &str) -> Result<Vec<Vec<f64>>, String> {
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let row = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<f64>().map_err(|_| format!("line {}: '{s}' is not a number", n + 1)))
            .collect::<Result<Vec<f64>, String>>()?;
        if let Some(h) = row.iter().find(|h| !(h.is_finite() && **h >= 0.0)) {
            return Err(format!("line {}: height {h} m: heights must be finite and >= 0 (the floor is z = 0)", n + 1));
        }
        if rows.first().is_some_and(|r| r.len() != row.len()) {
            return Err(format!("line {}: {} heights where the first row has {}", n + 1, row.len(), rows[0].len()));
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err("no heights in the file".into());
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(kind: TerrainKind) -> TerrainSpec {
        TerrainSpec {
            kind,
            start_m: 1.0,
            length_m: 2.0,
            width_m: 1.0,
            height_m: 0.03,
            tile_m: 0.2,
            seed: 7,
            count: 2,
            tread_m: 0.5,
            angle_deg: 10.0,
            file: String::new(),
        }
    }

    #[test]
    fn flat_is_the_floor() {
        let t = Terrain::build(&spec(TerrainKind::Flat)).unwrap();
        assert!(t.is_flat());
        assert_eq!(t.height_at(3.0, 0.2), 0.0);
    }

    #[test]
    fn rough_tiles_stay_within_their_height_and_repeat_for_a_seed() {
        let s = spec(TerrainKind::Rough);
        let (a, b) = (Terrain::build(&s).unwrap(), Terrain::build(&s).unwrap());
        assert_eq!(a, b, "the same seed gives the same tiles");
        assert_eq!(a.boxes.len(), 10 * 5);
        let heights: Vec<f64> = (0..100).map(|k| a.height_at(1.0 + 0.02 * k as f64, 0.1)).collect();
        assert!(heights.iter().all(|h| (0.0..=0.03).contains(h)), "{heights:?}");
        assert!(heights.iter().any(|h| *h > 0.01), "some tile stands up: {heights:?}");
        assert_eq!(a.height_at(0.5, 0.0), 0.0, "level before the start");
        assert_eq!(a.height_at(2.0, 0.6), 0.0, "the floor beside the strip");
        let other = Terrain::build(&TerrainSpec { seed: 8, ..s }).unwrap();
        assert_ne!(a, other, "another seed, other tiles");
    }

    #[test]
    fn steps_go_up_and_down_again() {
        let t = Terrain::build(&spec(TerrainKind::Steps)).unwrap();
        let h = |x: f64| t.height_at(x, 0.0);
        // Two steps of 3 cm, treads of 0.5 m from x = 1: 0, 3, 6 (top), 3, 0.
        let expect = [(0.5, 0.0), (1.25, 0.03), (1.75, 0.06), (2.25, 0.03), (2.75, 0.0), (10.0, 0.0)];
        for (x, z) in expect {
            assert!((h(x) - z).abs() < 1e-12, "at x {x}: {} m, expected {z}", h(x));
        }
    }

    #[test]
    fn steps_down_first_raise_the_start() {
        let t = Terrain::build(&TerrainSpec { height_m: -0.05, count: 1, ..spec(TerrainKind::Steps) }).unwrap();
        assert!((t.height_at(0.0, 0.0) - 0.05).abs() < 1e-12, "the robot starts 5 cm up");
        assert!(t.height_at(1.25, 0.0).abs() < 1e-12, "down into the pit");
        assert!((t.height_at(3.0, 0.0) - 0.05).abs() < 1e-12, "and up again");
    }

    #[test]
    fn a_slope_rises_at_its_angle_then_levels() {
        let t = Terrain::build(&spec(TerrainKind::Slope)).unwrap();
        let tan = 10f64.to_radians().tan();
        assert!(t.height_at(0.9, 0.0).abs() < 1e-9);
        for x in [1.2, 2.0, 2.9] {
            assert!((t.height_at(x, 0.3) - (x - 1.0) * tan).abs() < 1e-9, "on the ramp at {x}");
        }
        assert!((t.height_at(4.0, 0.0) - 2.0 * tan).abs() < 1e-9, "level at the top");
        let down = Terrain::build(&TerrainSpec { angle_deg: -10.0, ..spec(TerrainKind::Slope) }).unwrap();
        assert!((down.height_at(0.0, 0.0) - 2.0 * tan).abs() < 1e-9, "a downhill starts raised");
        assert!((down.height_at(2.0, 0.0) - tan).abs() < 1e-9, "halfway down");
        assert!(down.height_at(5.0, 0.0).abs() < 1e-9);
    }

    #[test]
    fn a_heightfield_file_is_read_cell_by_cell() {
        let dir = std::env::temp_dir().join(format!("bound-terrain-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("field.txt");
        std::fs::write(&path, "# two rows of three cells\n0, 0.02, 0\n0.01 0 0.04\n").unwrap();
        let s = TerrainSpec { file: path.display().to_string(), tile_m: 0.1, ..spec(TerrainKind::Heightfield) };
        let t = Terrain::build(&s).unwrap();
        assert_eq!(t.boxes.len(), 3, "cells at the floor need no box");
        assert!((t.height_at(1.05, 0.0) - 0.02).abs() < 1e-12);
        assert!((t.height_at(1.15, -0.1) - 0.01).abs() < 1e-12);
        assert!((t.height_at(1.15, 0.1) - 0.04).abs() < 1e-12);
        std::fs::write(&path, "0 0.02\n0.01\n").unwrap();
        let e = Terrain::build(&s).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("first row has 2"), "{e}");
        std::fs::write(&path, "0 -0.02\n").unwrap();
        assert!(Terrain::build(&s).unwrap_err().to_string().contains(">= 0"));
        let missing = TerrainSpec { file: dir.join("none.txt").display().to_string(), ..s };
        assert!(Terrain::build(&missing).unwrap_err().to_string().contains("cannot read the heightfield file"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_index_finds_the_same_heights_as_every_box() {
        let rough = Terrain::build(&TerrainSpec { length_m: 6.0, width_m: 3.0, ..spec(TerrainKind::Rough) }).unwrap();
        let slope = Terrain::build(&spec(TerrainKind::Slope)).unwrap();
        for t in [rough, slope] {
            for k in 0..4000 {
                let (x, y) = (-1.0 + 0.00237 * k as f64, -1.7 + 0.00091 * k as f64);
                let every = t.boxes.iter().filter_map(|b| b.top_at(x, y)).fold(0.0, f64::max);
                assert_eq!(t.height_at(x, y), every, "at ({x}, {y})");
            }
        }
    }

    #[test]
    fn a_command_line_terrain_is_a_config_overlay() {
        let t = overlay_from_arg("rough, height_m=0.04,seed=3").unwrap();
        assert_eq!(t, "[sim.terrain]\nkind = \"rough\"\nheight_m = 0.04\nseed = 3\n");
        let f = overlay_from_arg("heightfield,file=my ground.txt").unwrap();
        assert!(f.contains("file = \"my ground.txt\""), "{f}");
        assert!(overlay_from_arg("bumpy").unwrap_err().to_string().contains("use flat, rough"));
        assert!(overlay_from_arg("steps,height").unwrap_err().to_string().contains("KEY=VALUE"));
    }

    #[test]
    fn bad_specs_say_what_to_change() {
        let e = Terrain::build(&TerrainSpec { start_m: 0.1, ..spec(TerrainKind::Rough) }).unwrap_err().to_string();
        assert!(e.contains("start_m") && e.contains("level ground"), "{e}");
        let e = Terrain::build(&TerrainSpec { tile_m: 0.001, length_m: 100.0, ..spec(TerrainKind::Rough) })
            .unwrap_err()
            .to_string();
        assert!(e.contains("larger tiles"), "{e}");
        assert!(Terrain::build(&TerrainSpec { angle_deg: 60.0, ..spec(TerrainKind::Slope) }).is_err());
    }
}
