//! The student's own signals from the course stream (`integral1[V]` in the layout): named with
//! their units, kept beside the built-in traces sample by sample, a float that is NaN or
//! infinite kept as missing and counted.

use protocol::legacy::{Layout, MAX_USER};

use super::Trace;

/// The layout's user signals and their values, one per stored sample.
#[derive(Debug, Clone, Default)]
pub struct UserSignals {
    /// Name and unit of each, in the layout's order.
    pub names: Vec<(String, String)>,
    traces: Vec<Trace>,
    /// Per signal: the samples whose float was NaN or infinite (kept as missing).
    pub missing: Vec<u64>,
}

impl UserSignals {
    /// Takes the user signals `layout` names (none: the built-in traces only). Values stored
    /// before are kept where the names are the same, forgotten otherwise.
    pub fn declare(&mut self, layout: &Layout) {
        let names: Vec<(String, String)> =
            layout.users().iter().map(|u| (u.name.as_str().to_owned(), u.unit.as_str().to_owned())).collect();
        if names != self.names {
            *self = UserSignals { traces: vec![Trace::default(); names.len()], missing: vec![0; names.len()], names };
        }
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The `i`-th signal's values, one per stored sample (NaN where missing).
    pub fn trace(&self, i: usize) -> Option<&Trace> {
        self.traces.get(i)
    }

    /// Stores one sample's values as the `index`-th stored sample: any sample stored before
    /// without them (a built-in sample, a signal declared late) is missing.
    pub(super) fn push(&mut self, values: &[Option<f32>; MAX_USER], index: usize) {
        for (i, (trace, missing)) in self.traces.iter_mut().zip(&mut self.missing).enumerate() {
            while trace.len() < index {
                trace.push(f32::NAN);
            }
            match values.get(i).copied().flatten().filter(|v| v.is_finite()) {
                Some(v) => trace.push(v),
                None => {
                    *missing += 1;
                    trace.push(f32::NAN);
                }
            }
        }
    }
}
