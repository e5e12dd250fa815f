//! How far one run's figures are from the next: the spread of each figure over draws of
//! the same experiment that differ only in when bounding begins.
//!
//! The runs are deterministic, but a bound is chaotic: a start one tick later changes
//! nothing visible for tens of seconds, and then moves the figures at the end of a 90 s run
//! (README, "How far one run is from the next"). A difference between two settings smaller
//! than the spread of either is not a difference.

use serde_json::{json, Map, Value};

/// The spread of one figure over the draws.
#[derive(Debug, Clone, PartialEq)]
pub struct Spread {
    /// Each draw's value, in draw order; `None` where it had none (e.g. no fall).
    pub values: Vec<Option<f64>>,
}

impl Spread {
    fn numbers(&self) -> Vec<f64> {
        let mut v: Vec<f64> = self.values.iter().flatten().copied().collect();
        v.sort_by(f64::total_cmp);
        v
    }

    /// Smallest, median and largest of the draws that had a value.
    pub fn min_median_max(&self) -> Option<(f64, f64, f64)> {
        let v = self.numbers();
        let n = v.len();
        (n > 0).then(|| {
            let median = if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 };
            (v[0], median, v[n - 1])
        })
    }

    /// How many draws had a value (for a fall: how many fell).
    pub fn count(&self) -> usize {
        self.values.iter().flatten().count()
    }

    pub fn to_json(&self) -> Value {
        let mmm = self.min_median_max();
        json!({
            "values": self.values,
            "count": self.count(),
            "min": mmm.map(|m| m.0),
            "median": mmm.map(|m| m.1),
            "max": mmm.map(|m| m.2),
        })
    }
}

/// The spread of every number-or-null field the templates' figure objects (`figures_json`)
/// hold in all `draws`, by template and field. A field that is an object or an array in any
/// draw, or missing from one, is left out.
pub fn of_templates(draws: &[&Map<String, Value>]) -> Map<String, Value> {
    let mut out = Map::new();
    let Some(first) = draws.first() else { return out };
    for (template, figures) in first.iter() {
        let Some(fields) = figures.as_object() else { continue };
        let mut spreads = Map::new();
        for key in fields.keys() {
            if let Some(s) = field_spread(draws, template, key) {
                spreads.insert(key.clone(), s.to_json());
            }
        }
        out.insert(template.clone(), Value::Object(spreads));
    }
    out
}

/// The spread of `template`'s `key` over `draws`, if it is a number or null in each.
pub fn field_spread(draws: &[&Map<String, Value>], template: &str, key: &str) -> Option<Spread> {
    let values = draws
        .iter()
        .map(|d| match d.get(template)?.get(key)? {
            Value::Null => Some(None),
            v => v.as_f64().map(Some),
        })
        .collect::<Option<Vec<_>>>()?;
    Some(Spread { values })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn draw(top: f64, fell: Option<f64>) -> Map<String, Value> {
        let figures = json!({ "slip": { "top_speed_mps": top, "fell_at_s": fell, "causes": { "forward": 1.0 } } });
        figures.as_object().expect("object").clone()
    }

    #[test]
    fn min_median_and_max_of_the_draws() {
        let s = Spread { values: vec![Some(3.0), Some(1.0), Some(2.0), Some(10.0)] };
        assert_eq!(s.min_median_max(), Some((1.0, 2.5, 10.0)));
        let s = Spread { values: vec![Some(3.0), None, Some(1.0)] };
        assert_eq!(s.min_median_max(), Some((1.0, 2.0, 3.0)));
        assert_eq!(s.count(), 2);
        assert_eq!(Spread { values: vec![None, None] }.min_median_max(), None);
    }

    #[test]
    fn every_number_field_of_every_template_is_spread_in_draw_order() {
        let draws = [draw(4.07, None), draw(4.05, Some(81.5)), draw(4.06, None)];
        let refs: Vec<&Map<String, Value>> = draws.iter().collect();
        let out = of_templates(&refs);
        let top = &out["slip"]["top_speed_mps"];
        assert_eq!(top["values"], json!([4.07, 4.05, 4.06]));
        assert_eq!(
            (top["min"].as_f64(), top["median"].as_f64(), top["max"].as_f64()),
            (Some(4.05), Some(4.06), Some(4.07))
        );
        let fell = &out["slip"]["fell_at_s"];
        assert_eq!(fell["values"], json!([null, 81.5, null]));
        assert_eq!(fell["count"], json!(1), "one draw of three fell");
        assert!(out["slip"].get("causes").is_none(), "objects are not spread");
    }

    #[test]
    fn a_field_missing_from_one_draw_is_left_out() {
        let mut second = draw(4.05, None);
        second["slip"].as_object_mut().expect("object").remove("top_speed_mps");
        let draws = [draw(4.07, None), second];
        let refs: Vec<&Map<String, Value>> = draws.iter().collect();
        let out = of_templates(&refs);
        assert!(out["slip"].get("top_speed_mps").is_none());
        assert!(out["slip"].get("fell_at_s").is_some());
    }
}
