//! Where a plot's legend goes: inside the plotting area, in the corner its lines leave
//! emptiest, or beside the plot when the legend is too tall for a corner.

/// A legend row's height, px, at the plots' 14 px label font.
pub const ROW_PX: u32 = 18;
/// Padding above the first and below the last row, px.
const PAD_PX: u32 = 10;
/// Width of one label character, px: DejaVu Sans at 14 px averages about 7.5.
const CHAR_PX: f64 = 7.5;
/// The swatch and the space around it before a label, px.
const SWATCH_PX: u32 = 40;
/// A legend taller or wider than this share of the plot goes beside it.
const MAX_INSIDE_SHARE: f64 = 0.5;
/// Samples taken along a line per plot width (or height) of its length.
const SAMPLES_PER_SPAN: f64 = 200.0;

/// A corner of the plotting area.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Corner {
    UpperLeft,
    UpperRight,
    LowerLeft,
    LowerRight,
}

impl Corner {
    /// Every corner, in the order preferred when two are equally empty.
    pub const ALL: [Corner; 4] = [Corner::UpperLeft, Corner::UpperRight, Corner::LowerLeft, Corner::LowerRight];
}

/// Where a legend is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    Inside(Corner),
    /// Right of the plotting area, in a margin this wide (px).
    Beside {
        width_px: u32,
    },
}

/// A legend's size in pixels, `(width, height)`, for these labels.
pub fn size_px(labels: &[&str]) -> (u32, u32) {
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    let width = SWATCH_PX + (longest as f64 * CHAR_PX).ceil() as u32;
    (width, PAD_PX * 2 + ROW_PX * labels.len() as u32)
}

/// One line's points in plot units, `[0, 1]` across the range `(x0, x1, y0, y1)`.
type Unit = (f64, f64);

fn to_unit(p: (f64, f64), range: (f64, f64, f64, f64)) -> Unit {
    let (x0, x1, y0, y1) = range;
    ((p.0 - x0) / (x1 - x0), (p.1 - y0) / (y1 - y0))
}

/// Points along a line, `SAMPLES_PER_SPAN` per plot span of its length; a dotted line
/// is its points alone.
fn samples(points: &[(f64, f64)], dots: bool, range: (f64, f64, f64, f64)) -> Vec<Unit> {
    let unit: Vec<Unit> = points.iter().map(|&p| to_unit(p, range)).collect();
    if dots || unit.len() < 2 {
        return unit;
    }
    let mut out = Vec::new();
    for w in unit.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = ((b.0 - a.0).hypot(b.1 - a.1) * SAMPLES_PER_SPAN).ceil().max(1.0) as usize;
        out.extend((0..n).map(|k| {
            let s = k as f64 / n as f64;
            (a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1))
        }));
    }
    out.push(*unit.last().expect("two points or more"));
    out
}

/// Whether a point in plot units lies under a legend of `share` (width, height of the
/// plot) in `corner`.
fn covers(corner: Corner, share: (f64, f64), p: Unit) -> bool {
    let in_x = match corner {
        Corner::UpperLeft | Corner::LowerLeft => p.0 <= share.0,
        Corner::UpperRight | Corner::LowerRight => p.0 >= 1.0 - share.0,
    };
    let in_y = match corner {
        Corner::UpperLeft | Corner::UpperRight => p.1 >= 1.0 - share.1,
        Corner::LowerLeft | Corner::LowerRight => p.1 <= share.1,
    };
    in_x && in_y
}

/// Where the legend of `lines` (points, dotted) goes on a plotting area of `plot_px`
/// showing `range`: beside the plot when it is taller or wider than half the area, else in
/// the corner it would hide the fewest line samples in.
pub fn place(
    lines: &[(&[(f64, f64)], bool)],
    labels: &[&str],
    range: (f64, f64, f64, f64),
    plot_px: (u32, u32),
) -> Placement {
    let (w, h) = size_px(labels);
    let share = (f64::from(w) / f64::from(plot_px.0.max(1)), f64::from(h) / f64::from(plot_px.1.max(1)));
    if share.1 > MAX_INSIDE_SHARE || share.0 > MAX_INSIDE_SHARE {
        return Placement::Beside { width_px: w };
    }
    let all: Vec<Unit> = lines.iter().flat_map(|(points, dots)| samples(points, *dots, range)).collect();
    let hidden = |c: Corner| all.iter().filter(|&&p| covers(c, share, p)).count();
    let best = Corner::ALL.into_iter().min_by_key(|&c| hidden(c)).expect("four corners");
    Placement::Inside(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    const RANGE: (f64, f64, f64, f64) = (0.0, 10.0, 0.0, 10.0);
    const PLOT: (u32, u32) = (800, 400);

    #[test]
    fn a_rising_line_leaves_the_upper_left_and_lower_right_corners() {
        let rising = [(0.0, 0.0), (10.0, 10.0)];
        let p = place(&[(&rising, false)], &["rising"], RANGE, PLOT);
        assert_eq!(p, Placement::Inside(Corner::UpperLeft));
    }

    #[test]
    fn a_line_along_the_top_sends_the_legend_down() {
        // A limit near the top and a line rising to it from the lower left: the lower
        // right is the only empty corner.
        let limit = [(0.0, 9.5), (10.0, 9.5)];
        let rising = [(0.0, 1.0), (10.0, 9.0)];
        let p = place(&[(&limit, false), (&rising, false)], &["limit", "rising"], RANGE, PLOT);
        assert_eq!(p, Placement::Inside(Corner::LowerRight));
    }

    #[test]
    fn a_long_line_of_two_points_hides_more_than_a_few_dots() {
        // The line's two points lie one in each upper corner; along its length it hides
        // far more of those corners than the three dots in each lower one.
        let top = [(0.0, 10.0), (10.0, 10.0)];
        let dots = [(0.1, 0.1), (0.2, 0.2), (0.3, 0.3), (9.9, 0.1), (9.8, 0.2), (9.7, 0.3)];
        let p = place(&[(&top, false), (&dots, true)], &["top", "dots"], RANGE, PLOT);
        assert_eq!(p, Placement::Inside(Corner::LowerLeft));
    }

    #[test]
    fn dots_count_where_they_are_and_not_between() {
        let dots = [(0.0, 10.0), (10.0, 0.0)];
        let p = place(&[(&dots, true)], &["d"], RANGE, PLOT);
        // The upper left and lower right each hold a dot; the upper right and lower left none.
        assert_eq!(p, Placement::Inside(Corner::UpperRight));
    }

    #[test]
    fn a_legend_taller_than_half_the_plot_goes_beside_it() {
        let labels = ["one", "two", "three", "four", "five", "six", "seven", "a longer eighth label"];
        let (w, h) = size_px(&labels);
        assert_eq!(h, 2 * PAD_PX + 8 * ROW_PX);
        let p = place(&[], &labels, RANGE, (700, 2 * h - 10));
        assert_eq!(p, Placement::Beside { width_px: w });
        assert!(w > SWATCH_PX + 20 * 7, "width {w} px fits the longest label");
        let p = place(&[], &labels, RANGE, (700, 2 * h + 10));
        assert!(matches!(p, Placement::Inside(_)));
    }
}
