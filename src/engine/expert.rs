//! The expert systems that tune `j`, `m` and the weight corrections `kw`
//! online (paper section V.A, Table 2, eqs. 26-29).
//!
//! Expert system 1 reads `E1 = b / b*` (eq. 28), the distance to the nearest
//! target estimate not yet confirmed over the warning distance, and selects
//! `j` and `kw3`. Expert system 2 reads `E2 = N_T* / N_T` (eq. 29), the
//! share of targets found, and selects `kw1`, `kw2`, `m` (and, in the
//! published preset, `j = 4` once every target is found). A row applies from
//! its `from` value up to the next row's.

use serde::{Deserialize, Serialize};

/// A row of expert system 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct E1Row {
    pub from: f64,
    pub j: i32,
    pub kw3: f64,
}

/// A row of expert system 2.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct E2Row {
    pub from: f64,
    pub kw1: f64,
    pub kw2: f64,
    pub m: usize,
    /// Overrides expert system 1's `j` when set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub j: Option<i32>,
}

/// The published preset's rule near the area's edge.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BorderRule {
    /// Within this share of the area's length from the west or east edge.
    pub x_share: f64,
    /// Within this share of the area's width from the south or north edge.
    pub y_share: f64,
    pub m: usize,
    pub kw3: f64,
}

/// Both expert systems.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpertTable {
    /// Target warning distance `b*`, metres (eq. 28).
    pub b_star: f64,
    pub e1: Vec<E1Row>,
    pub e2: Vec<E2Row>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub border: Option<BorderRule>,
}

/// What the expert systems ask for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ExpertOutput {
    pub j: i32,
    pub m: usize,
    /// `kw1, kw2, kw3` (eq. 26).
    pub kw: [f64; 3],
}

fn row<T>(rows: &[T], from: impl Fn(&T) -> f64, x: f64) -> &T {
    rows.iter().rev().find(|r| x >= from(r)).unwrap_or(&rows[0])
}

impl ExpertTable {
    /// Table 2 of the paper.
    pub fn paper() -> Self {
        ExpertTable {
            b_star: 160.0,
            e1: vec![
                E1Row {
                    from: 0.0,
                    j: 2,
                    kw3: 2.0,
                },
                E1Row {
                    from: 1.0,
                    j: 4,
                    kw3: 1.0,
                },
                E1Row {
                    from: 2.0,
                    j: 8,
                    kw3: 0.8,
                },
            ],
            e2: vec![
                E2Row {
                    from: 0.0,
                    kw1: 1.0,
                    kw2: 1.0,
                    m: 4,
                    j: None,
                },
                E2Row {
                    from: 0.8,
                    kw1: 0.8,
                    kw2: 1.2,
                    m: 6,
                    j: None,
                },
                E2Row {
                    from: 1.0,
                    kw1: 0.4,
                    kw2: 1.6,
                    m: 8,
                    j: None,
                },
            ],
            border: None,
        }
    }

    /// The authors' published values (model spec 11).
    pub fn published() -> Self {
        ExpertTable {
            b_star: 160.0,
            e1: vec![
                E1Row {
                    from: 0.0,
                    j: 2,
                    kw3: 2.0,
                },
                E1Row {
                    from: 1.0,
                    j: 4,
                    kw3: 1.0,
                },
                E1Row {
                    from: 2.0,
                    j: 6,
                    kw3: 0.8,
                },
            ],
            e2: vec![
                E2Row {
                    from: 0.0,
                    kw1: 1.0,
                    kw2: 1.0,
                    m: 8,
                    j: None,
                },
                E2Row {
                    from: 0.75,
                    kw1: 0.8,
                    kw2: 1.2,
                    m: 10,
                    j: None,
                },
                E2Row {
                    from: 1.0,
                    kw1: 0.4,
                    kw2: 1.6,
                    m: 12,
                    j: Some(4),
                },
            ],
            border: Some(BorderRule {
                x_share: 0.05,
                y_share: 0.10,
                m: 10,
                kw3: 0.0,
            }),
        }
    }

    /// The fixed-wing default: `j = 12` always (clamped to what the type can
    /// fly), search terms and horizon by expert system 2.
    pub fn fixed_wing() -> Self {
        let mut t = ExpertTable::paper();
        t.e1 = vec![E1Row {
            from: 0.0,
            j: 12,
            kw3: 1.0,
        }];
        for r in &mut t.e2 {
            r.m = 4;
        }
        t
    }

    /// Largest horizon the table can ask for.
    pub fn largest_horizon(&self) -> usize {
        let rows = self.e2.iter().map(|r| r.m).max().unwrap_or(1);
        rows.max(self.border.map_or(0, |b| b.m))
    }

    /// Both expert systems for inputs `e1` (eq. 28) and `e2` (eq. 29).
    pub fn evaluate(&self, e1: f64, e2: f64, near_border: bool) -> ExpertOutput {
        let r1 = row(&self.e1, |r| r.from, e1);
        let r2 = row(&self.e2, |r| r.from, e2);
        let mut out = ExpertOutput {
            j: r2.j.unwrap_or(r1.j),
            m: r2.m,
            kw: [r2.kw1, r2.kw2, r1.kw3],
        };
        if let (true, Some(b)) = (near_border, self.border) {
            out.m = b.m;
            out.kw[2] = b.kw3;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table2_by_hand() {
        let t = ExpertTable::paper();
        // b = 100 m: E1 = 100/160 = 0.625 -> j = 2, kw3 = 2; nothing found.
        let o = t.evaluate(100.0 / 160.0, 0.0, false);
        assert_eq!((o.j, o.m, o.kw), (2, 4, [1.0, 1.0, 2.0]));
        // b = 200 m: E1 = 1.25; 4 of 5 found: E2 = 0.8.
        let o = t.evaluate(200.0 / 160.0, 4.0 / 5.0, false);
        assert_eq!((o.j, o.m, o.kw), (4, 6, [0.8, 1.2, 1.0]));
        // Far and all found.
        let o = t.evaluate(f64::INFINITY, 1.0, false);
        assert_eq!((o.j, o.m, o.kw), (8, 8, [0.4, 1.6, 0.8]));
        // Just below a boundary stays in the lower row.
        assert_eq!(t.evaluate(1.999, 0.79, false).j, 4);
    }

    #[test]
    fn published_preset_overrides() {
        let t = ExpertTable::published();
        let o = t.evaluate(3.0, 1.0, false);
        assert_eq!((o.j, o.m), (4, 12));
        let o = t.evaluate(3.0, 0.76, true);
        assert_eq!((o.j, o.m, o.kw[2]), (6, 10, 0.0));
        assert_eq!(t.largest_horizon(), 12);
    }
}
