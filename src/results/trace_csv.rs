//! The per-step trace CSV of `simulate --trace`, written while the run goes (a model recorder).

use std::io::Write;

use crate::model::{RECORDED, recorded_values};

/// The columns of a per-step trace CSV (`simulate --trace`), in order: the model's recorded
/// signals (one list, `model::RECORDED_SIGNALS`); the LTM adds [`LTM_TRACE_COLUMNS`].
pub const TRACE_COLUMNS: [&str; RECORDED] = crate::model::RECORDED_SIGNALS;

/// The LTM's operating points, after [`TRACE_COLUMNS`].
pub const LTM_TRACE_COLUMNS: [&str; 2] = ["motor_speed_rpm", "motor_torque_nm"];

/// The per-step trace CSV written while the run goes (`simulate --trace`): one row per step in
/// the columns above, nothing held in memory (a 14-day drive has 12 million steps, about 2 GB
/// as an in-memory trace). It is a model recorder; the first write error is kept and
/// returned by [`TraceCsvWriter::finish`] (the loop itself never builds an error).
pub struct TraceCsvWriter<W: Write> {
    out: W,
    error: Option<std::io::Error>,
}

impl<W: Write> TraceCsvWriter<W> {
    /// Starts the file with its header (`ltm`: with the LTM's two columns).
    pub fn new(out: W, ltm: bool) -> Self {
        let mut writer = TraceCsvWriter { out, error: None };
        let mut header = TRACE_COLUMNS.join(",");
        if ltm {
            header.push(',');
            header.push_str(&LTM_TRACE_COLUMNS.join(","));
        }
        header.push('\n');
        writer.write(header.as_bytes());
        writer
    }

    fn write(&mut self, bytes: &[u8]) {
        if self.error.is_none()
            && let Err(err) = self.out.write_all(bytes)
        {
            self.error = Some(err);
        }
    }

    /// One row: the values as Rust prints them (shortest form that reads back exactly).
    fn row(&mut self, values: &[f64]) {
        if self.error.is_some() {
            return;
        }
        for (k, v) in values.iter().enumerate() {
            let written = if k == 0 { write!(self.out, "{v}") } else { write!(self.out, ",{v}") };
            if let Err(err) = written {
                self.error = Some(err);
                return;
            }
        }
        self.write(b"\n");
    }

    /// Flushes and returns the writer, or the first write error.
    pub fn finish(mut self) -> std::io::Result<W> {
        if let Some(err) = self.error.take() {
            return Err(err);
        }
        self.out.flush()?;
        Ok(self.out)
    }
}

impl<W: Write> crate::model::Recorder<crate::model::StepRecord> for TraceCsvWriter<W> {
    fn record(&mut self, step: &crate::model::StepRecord) {
        self.row(&recorded_values(step));
    }
}

impl<W: Write> crate::model::Recorder<crate::model::ltm::LtmStep> for TraceCsvWriter<W> {
    fn record(&mut self, step: &crate::model::ltm::LtmStep) {
        let mut values = [0.0; RECORDED + LTM_TRACE_COLUMNS.len()];
        values[..RECORDED].copy_from_slice(&recorded_values(&step.as_step_record()));
        values[RECORDED] = step.motor_speed_rpm;
        values[RECORDED + 1] = step.motor_torque_nm;
        self.row(&values);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The trace as the in-memory recorder keeps it, formatted in the CSV's column order.
    fn csv_of(trace: &crate::model::Trace, ltm: bool) -> String {
        let t = trace;
        let mut columns: Vec<&Vec<f64>> = t.recorded_columns().to_vec();
        let mut header: Vec<&str> = TRACE_COLUMNS.to_vec();
        if ltm {
            columns.extend([&t.motor_speed_rpm, &t.motor_torque_nm]);
            header.extend(LTM_TRACE_COLUMNS);
        }
        let mut out = header.join(",") + "\n";
        for k in 0..t.len() {
            let row: Vec<String> = columns.iter().map(|c| c[k].to_string()).collect();
            out.push_str(&row.join(","));
            out.push('\n');
        }
        out
    }

    #[test]
    fn the_streamed_trace_equals_the_recorded_one() {
        use crate::model::{Mode, SimOptions, avm, ltm};
        let (cycle, scenario) = (crate::cycle::Cycle::nedc(), crate::scenario::Scenario::test_cycle());
        let leaf = crate::vehicle::Vehicle::resolve("leaf-ze0").unwrap();
        let options = SimOptions { keep_trace: true, ..SimOptions::default() };
        for ltm_model in [false, true] {
            let (expected, streamed) = if ltm_model {
                let (r, trace) = ltm::simulate(&leaf, &scenario, Mode::Electric, &cycle, &options).unwrap();
                let mut writer = TraceCsvWriter::new(Vec::new(), true);
                let s = ltm::simulate_recorded(&leaf, &scenario, Mode::Electric, &cycle, 0.1, &mut writer).unwrap();
                assert_eq!(r, s);
                (csv_of(&trace.unwrap(), true), writer.finish().unwrap())
            } else {
                let (r, trace) = avm::simulate(&leaf, &scenario, Mode::Electric, &cycle, &options).unwrap();
                let mut writer = TraceCsvWriter::new(Vec::new(), false);
                let s = avm::simulate_recorded(&leaf, &scenario, Mode::Electric, &cycle, 0.1, &mut writer).unwrap();
                assert_eq!(r, s);
                (csv_of(&trace.unwrap(), false), writer.finish().unwrap())
            };
            assert_eq!(String::from_utf8(streamed).unwrap(), expected, "ltm {ltm_model}");
        }
    }
}
