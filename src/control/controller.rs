//! The running controller: RST recursion → compensator → clip, with the state the FMU saves.

use serde::{Deserialize, Serialize};

use super::compensator;
use super::rst::{self, RstDesign};
use super::{ControlError, ControllerSpec};
use crate::model::Hammerstein;

/// A running controller (state = past commands and outputs). Clone + serde for FMU state.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Controller {
    spec: ControllerSpec,
    model: Hammerstein,
    ts: f64,
    design: RstDesign,
    /// Past linear commands, newest first: `u_mem[0]` = u_pp(t−1); length deg F.
    u_mem: Vec<f64>,
    /// Past measured outputs, newest first: `y_mem[0]` = y(t−1); length deg G.
    y_mem: Vec<f64>,
    /// False until the first finite sample after `new`/`reset` (which fills the history).
    started: bool,
}

impl Controller {
    /// Design the controller for `model` at sample period `ts` (s).
    pub fn new(model: &Hammerstein, spec: &ControllerSpec, ts: f64) -> Result<Self, ControlError> {
        model.validate().map_err(|e| ControlError::Spec(e.to_string()))?;
        spec.validate(ts)?;
        let band = model.deadzone.b_r.max(-model.deadzone.b_l);
        if spec.u_max <= band {
            return Err(ControlError::Spec(format!(
                "u_max = {} V does not exceed the dead band (b_l = {}, b_r = {}): the valve could never open",
                spec.u_max, model.deadzone.b_l, model.deadzone.b_r
            )));
        }
        let design = rst::design(&model.arx, &spec.poles, ts)?;
        let nf = design.f.len() - 1;
        let ng = design.g.len() - 1;
        Ok(Controller {
            spec: *spec,
            model: model.clone(),
            ts,
            design,
            u_mem: vec![0.0; nf],
            y_mem: vec![0.0; ng],
            started: false,
        })
    }

    /// The command u(t_k) in V from r(t_k) and y(t_k) in m (direct feedthrough).
    ///
    /// A non-finite `r` or `y` (or a command that overflows) gives `u = 0` (the spool null: the
    /// valve closes and the cylinder holds) and the sample is recorded in the history as "valve at
    /// null, position unchanged", so the next finite sample continues from a finite state.
    pub fn step(&mut self, r: f64, y: f64) -> f64 {
        let s = self.sample(r, y);
        self.record(s)
    }

    /// The command [`step`](Self::step) would return for `(r, y)`, without changing the state:
    /// a host that reads the output before it advances the sample (an FMU's fmi2GetReal before
    /// fmi2DoStep) needs u(t_k) without committing it. Same code path as `step`, so the two
    /// agree bit for bit.
    pub fn peek(&self, r: f64, y: f64) -> f64 {
        self.evaluate(r, y).command()
    }

    /// The sample `step(r, y)` would take, evaluated but not committed: [`commit`](Self::commit)
    /// records it later without computing it again (an FMU reads `u` at t_k, then fmi2DoStep
    /// commits that very sample). `step(r, y)` is `commit(evaluate(r, y))`.
    pub fn evaluate(&self, r: f64, y: f64) -> Pending {
        Pending(self.sample(r, y))
    }

    /// [`evaluate`](Self::evaluate) written straight into `out`, and its command. The FMU keeps
    /// the sample for its fmi2DoStep: returned by value, it went through a temporary whose copy
    /// (wide loads over the narrow stores that wrote it) stalled every read of `u`. Here the
    /// sample is computed in place (its body inlined, this function not), so it is stored once.
    #[inline(never)]
    pub fn evaluate_into(&self, r: f64, y: f64, out: &mut Option<Pending>) -> f64 {
        let p = out.insert(Pending(self.sample_body(r, y)));
        p.command()
    }

    /// Record a sample from [`evaluate`](Self::evaluate) and return its command. The state must
    /// not have changed since that `evaluate` (else the history gets another state's sample).
    pub fn commit(&mut self, p: Pending) -> f64 {
        self.record(p.0)
    }

    /// Everything `step` computes before it touches the history.
    #[inline]
    fn sample(&self, r: f64, y: f64) -> Sample {
        self.sample_body(r, y)
    }

    /// The body of [`sample`](Self::sample), always inlined (see [`evaluate_into`](Self::evaluate_into)).
    #[inline(always)]
    fn sample_body(&self, r: f64, y: f64) -> Sample {
        if !(r.is_finite() && y.is_finite()) {
            return Sample::Hold;
        }
        let d = &self.design;
        let mut u_pp = d.h * r - d.g[0] * y;
        if self.started {
            for (gi, yi) in d.g[1..].iter().zip(&self.y_mem) {
                u_pp -= gi * yi;
            }
            for (fi, ui) in d.f[1..].iter().zip(&self.u_mem) {
                u_pp -= fi * ui;
            }
        } else {
            // Bumpless start: the past is at rest at the first measured position, valve at null
            // (the history `commit` writes before it pushes this sample).
            for gi in &d.g[1..] {
                u_pp -= gi * y;
            }
            for fi in &d.f[1..] {
                u_pp -= fi * 0.0;
            }
        }
        if !u_pp.is_finite() {
            return Sample::Overflow { y };
        }
        // FFIDZ's DE asks whether the valve must open to the right (u > 0) to close the error:
        // e > 0 for a plant whose positive command raises y, e < 0 for one wired the other way
        // (B(1) < 0, so H = T(1)/B(1) < 0: T(1) > 0 for poles inside the unit circle).
        let e = r - y;
        let e_push = if d.h < 0.0 { -e } else { e };
        let branch = compensator::branch(self.spec.mode, &self.model.deadzone, &self.spec.comp, u_pp, e_push);
        let raw = branch.apply(u_pp);
        let u = raw.clamp(-self.spec.u_max, self.spec.u_max);
        // Anti-windup: remember the linear command that yields the applied u on this branch.
        let remembered = if u == raw { u_pp } else { branch.invert(u) };
        Sample::Run { u, remembered, y }
    }

    /// Record an evaluated sample in the history and return its command.
    #[inline]
    fn record(&mut self, s: Sample) -> f64 {
        match s {
            Sample::Hold => self.hold_sample(),
            Sample::Overflow { y } => {
                self.start_at(y);
                self.hold_sample()
            }
            Sample::Run { u, remembered, y } => {
                self.start_at(y);
                push(&mut self.u_mem, remembered);
                push(&mut self.y_mem, y);
                u
            }
        }
    }

    /// Bumpless start on the first finite sample: the past at rest at `y`, valve at null.
    #[inline]
    fn start_at(&mut self, y: f64) {
        if !self.started {
            self.y_mem.fill(y);
            self.u_mem.fill(0.0);
            self.started = true;
        }
    }

    fn hold_sample(&mut self) -> f64 {
        if self.started {
            let y_last = self.y_mem.first().copied();
            push(&mut self.u_mem, 0.0);
            if let Some(v) = y_last {
                push(&mut self.y_mem, v);
            }
        }
        0.0
    }

    /// Back to the state right after design (no history).
    pub fn reset(&mut self) {
        self.u_mem.fill(0.0);
        self.y_mem.fill(0.0);
        self.started = false;
    }

    pub fn design(&self) -> &RstDesign {
        &self.design
    }
    pub fn spec(&self) -> &ControllerSpec {
        &self.spec
    }
    pub fn model(&self) -> &Hammerstein {
        &self.model
    }
    pub fn ts(&self) -> f64 {
        self.ts
    }
}

/// A sample evaluated by [`Controller::evaluate`], not yet committed (serialisable: an FMU state
/// captured between a read of `u` and the step holds one).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Pending(Sample);

impl Pending {
    /// The command u in V this sample sends.
    pub fn command(&self) -> f64 {
        match self.0 {
            Sample::Hold | Sample::Overflow { .. } => 0.0,
            Sample::Run { u, .. } => u,
        }
    }

    /// True when finite inputs gave a non-finite linear command, so the sample holds the valve at
    /// null: a host that can report it (an FMU) should, where the rig's loop just holds.
    pub fn overflowed(&self) -> bool {
        matches!(self.0, Sample::Overflow { .. })
    }
}

/// One evaluated sample, before it is committed to the history.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
enum Sample {
    /// A non-finite input: u = 0, held in the history (if started).
    Hold,
    /// Finite inputs but a non-finite linear command: the history starts at `y` (if it had not),
    /// then the sample is held.
    Overflow { y: f64 },
    /// The command `u`, the linear command to remember (anti-windup) and the measured output.
    Run { u: f64, remembered: f64, y: f64 },
}

/// Shift a newest-first history by one and put `v` in front (no allocation).
#[inline]
fn push(hist: &mut [f64], v: f64) {
    crate::model::push_front(hist, v);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Mode;
    use crate::model::{Arx, DeadZone};

    fn model() -> Hammerstein {
        Hammerstein::new(
            DeadZone::new(-1.0, 0.8, 0.9, 1.1).unwrap(),
            Arx::new(vec![-1.6, 0.6, 0.01], vec![0.0007, 0.0003], 2).unwrap(),
        )
        .unwrap()
    }

    /// The whole state as text: a peek must leave every field as it was.
    fn state(c: &Controller) -> String {
        serde_json::to_string(c).unwrap()
    }

    /// Inputs that visit every path: the first sample (history not started), tracking, the
    /// clip (large error), non-finite inputs before and after the start, an overflowing command.
    fn inputs() -> Vec<(f64, f64)> {
        let mut v = vec![(f64::NAN, 0.0), (0.1, f64::INFINITY), (0.1, 0.02)];
        for k in 0..80 {
            v.push((0.1, 0.02 + 0.001 * k as f64));
        }
        v.extend([(5.0, -5.0), (0.1, f64::NAN), (1e308, -1e308), (0.1, 0.05), (-0.2, 0.3)]);
        for k in 0..40 {
            v.push((-0.05, 0.3 - 0.008 * k as f64));
        }
        v
    }

    #[test]
    fn peek_returns_what_step_commits_and_changes_nothing() {
        for mode in Mode::ALL {
            let spec = ControllerSpec { mode, u_max: 2.0, ..ControllerSpec::default() };
            let mut c = Controller::new(&model(), &spec, 0.01).unwrap();
            // The independent reference for "what step would return": step a clone.
            for (k, &(r, y)) in inputs().iter().enumerate() {
                let before = state(&c);
                let peeked = c.peek(r, y);
                let peeked_again = c.peek(r, y);
                assert_eq!(state(&c), before, "{mode:?} sample {k}: peek changed the state");
                let by_clone = c.clone().step(r, y);
                let mut via_commit = c.clone();
                let pending = via_commit.evaluate(r, y);
                assert_eq!(state(&via_commit), before, "{mode:?} sample {k}: evaluate changed the state");
                let committed = via_commit.commit(pending);
                let stepped = c.step(r, y);
                assert_eq!(committed.to_bits(), stepped.to_bits(), "{mode:?} sample {k}: commit(evaluate) != step");
                assert_eq!(state(&via_commit), state(&c), "{mode:?} sample {k}: commit(evaluate) left another state");
                assert_eq!(peeked.to_bits(), stepped.to_bits(), "{mode:?} sample {k} (r = {r}, y = {y})");
                assert_eq!(peeked_again.to_bits(), stepped.to_bits(), "{mode:?} sample {k}");
                assert_eq!(by_clone.to_bits(), stepped.to_bits(), "{mode:?} sample {k}");
            }
        }
    }

    /// The split into evaluate + commit keeps the start rules: a non-finite input before the
    /// first finite sample leaves the history unstarted (u = 0), an overflowing command on the
    /// first finite sample starts it at that y.
    #[test]
    fn start_rules_survive_the_split() {
        let spec = ControllerSpec { mode: Mode::Pp, u_max: 2.0, ..ControllerSpec::default() };
        let mut c = Controller::new(&model(), &spec, 0.01).unwrap();
        let fresh = state(&c);
        assert_eq!(c.step(f64::NAN, 0.1), 0.0);
        assert_eq!(state(&c), fresh, "a NaN before the start must not start the history");
        assert_eq!(c.step(1e308, -1e308), 0.0);
        assert!(c.started);
        assert!(c.y_mem.iter().all(|&v| v == -1e308), "history starts at the overflowing sample's y");
        assert!(c.u_mem.iter().all(|&v| v == 0.0));
    }
}
