//! Index layout of a model's decision variables and parameters.
//!
//! The code generator, the generated tables and the runtime all derive their
//! indices from this one place.
//!
//! ## Decision variables `x`
//! `[x_0 (7), h_0^j (4) for each ORCA human j]`, then for every step
//! `t = 0..K`: `[u_t (2), (xi_t^j (1), lambda_t^j (m)) for each j,
//! sigma_{t+1} (n_coll), x_{t+1} (7), h_{t+1}^j (4) for each j]`.
//! `x_t = (x, y, theta, v, omega, v_dot, omega_dot)`, `h = (px, py, vx, vy)`,
//! `lambda` are the lower-level multipliers (order: robot, other ORCA humans,
//! its `n_seg_orca` segments, speed, `xi >= 0`), `sigma` the clearance slacks (order: ORCA
//! humans, constant-velocity humans, segments).
//!
//! ## Parameters `p`
//! A common block (see [`Common`]) followed by one block of
//! [`STAGE_PARAMS`] per step: `[ref_x, ref_y, w_pos, t_next, w_heading, cos, sin]`, then, for
//! each step `t` and ORCA human `j`, the frozen ORCA cases of its agent lines
//! (robot, then the other ORCA humans in slot order), [`CASE_FLAGS`] each
//! (see [`crate::orca::AgentCase`]), then its frozen active set, two flags
//! `(frozen, active)` per lower-level constraint; they are used where the
//! common parameter `freeze_cases` is 1.
use crate::config::ModelConfig;

/// Robot state size.
pub const NX_ROBOT: usize = 7;
/// Robot input size.
pub const NU: usize = 2;
/// Human state size.
pub const NH: usize = 4;
/// Parameters per ORCA human slot: `h0 (4), radius, goal (2), speed, active`,
/// followed by the slot's [`Layout::n_seg_orca`] lower-level segments
/// ([`HSEG_PARAMS`] each; [`Layout::orca_slot_len`] in all).
pub const ORCA_SLOT_PARAMS: usize = 9;
/// Parameters per segment of an ORCA human's lower level: `a (2), b (2), active`.
pub const HSEG_PARAMS: usize = 5;
/// Parameters per constant-velocity human slot: `p0 (2), v0 (2), radius, active`.
pub const CV_SLOT_PARAMS: usize = 6;
/// Parameters per segment slot: `a (2), b (2), active, side` (the robot's
/// side, see [`crate::model::sided_dist_sq_point_segment`]).
pub const SEG_SLOT_PARAMS: usize = 6;
/// Per-step parameters: `ref (2), w_pos, t_next, w_heading, heading_ref
/// (cos, sin)`.
pub const STAGE_PARAMS: usize = 7;
/// Flags per agent line: `frozen, no_collision, on_circle, is_left` (the
/// case flags are used where `frozen` and the common `freeze_cases` are 1).
pub const CASE_FLAGS: usize = 4;

/// Offsets of the scalar parameters of the common block (after the slots).
#[allow(missing_docs)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Common {
    pub x0: usize,
    pub orca_slots: usize,
    pub cv_slots: usize,
    pub seg_slots: usize,
    pub robot_radius: usize,
    pub v_min: usize,
    pub v_max: usize,
    pub omega_max: usize,
    pub accel_max: usize,
    pub decel_max: usize,
    pub omega_dot_max: usize,
    pub inv_tau: usize,
    pub inv_tau_obst: usize,
    pub responsibility: usize,
    pub slack_weight: usize,
    pub radius_margin: usize,
    pub human_max_speed: usize,
    /// Complementarity relaxation `tau` (`lambda_i g_i = tau`), set by the solver.
    pub tau_relax: usize,
    pub human_margin: usize,
    pub segment_margin: usize,
    /// 1: robot-human clearance also at the midpoint of every step.
    pub midpoint_clearance: usize,
    pub w_v_dot: usize,
    pub w_omega: usize,
    pub w_omega_dot: usize,
    pub slack_l1: usize,
    pub slack_l2: usize,
    /// 1: the ORCA agent cases are the frozen flags; 0: computed from the
    /// variables.
    pub freeze_cases: usize,
    /// Size of the common block.
    pub len: usize,
}

/// Variable and parameter layout of one model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Horizon `K`.
    pub horizon: usize,
    /// ORCA humans.
    pub n_orca: usize,
    /// Constant-velocity humans.
    pub n_cv: usize,
    /// Segment slots (robot clearance).
    pub n_seg: usize,
    /// Segments in each ORCA human's lower level (its nearest, chosen per
    /// human at packing time; at most `n_seg`).
    pub n_seg_orca: usize,
    /// Lower-level constraints (= multipliers) per ORCA human and step.
    pub n_ll: usize,
    /// Clearance constraints per step.
    pub n_coll: usize,
    /// Variables of the initial block `[x_0, h_0^j]`.
    pub n_init: usize,
    /// Variables added per step.
    pub n_step: usize,
    /// Total decision variables.
    pub n_x: usize,
    /// Common parameter offsets.
    pub common: Common,
    /// Total parameters.
    pub n_p: usize,
}

impl Layout {
    /// The layout of a model.
    pub fn new(cfg: &ModelConfig) -> Layout {
        Self::from_sizes(
            cfg.sizes.horizon,
            cfg.sizes.n_orca,
            cfg.sizes.n_cv,
            cfg.sizes.n_seg,
            cfg.sizes.n_seg_orca,
        )
    }

    /// The layout for explicit sizes (`n_seg_orca` is capped at `n_seg`).
    pub fn from_sizes(
        horizon: usize,
        n_orca: usize,
        n_cv: usize,
        n_seg: usize,
        n_seg_orca: usize,
    ) -> Layout {
        let n_seg_orca = n_seg_orca.min(n_seg);
        let n_ll = if n_orca > 0 {
            n_orca + n_seg_orca + 2
        } else {
            0
        };
        let n_coll = n_orca + n_cv + n_seg;
        let n_init = NX_ROBOT + NH * n_orca;
        let n_step = NU + n_orca * (1 + n_ll) + n_coll + NX_ROBOT + NH * n_orca;
        let n_x = n_init + horizon * n_step;
        let mut k = 0;
        let mut take = |n: usize| {
            let o = k;
            k += n;
            o
        };
        let x0 = take(NX_ROBOT);
        let orca_slots = take((ORCA_SLOT_PARAMS + HSEG_PARAMS * n_seg_orca) * n_orca);
        let cv_slots = take(CV_SLOT_PARAMS * n_cv);
        let seg_slots = take(SEG_SLOT_PARAMS * n_seg);
        let common = Common {
            x0,
            orca_slots,
            cv_slots,
            seg_slots,
            robot_radius: take(1),
            v_min: take(1),
            v_max: take(1),
            omega_max: take(1),
            accel_max: take(1),
            decel_max: take(1),
            omega_dot_max: take(1),
            inv_tau: take(1),
            inv_tau_obst: take(1),
            responsibility: take(1),
            slack_weight: take(1),
            radius_margin: take(1),
            human_max_speed: take(1),
            tau_relax: take(1),
            human_margin: take(1),
            segment_margin: take(1),
            midpoint_clearance: take(1),
            w_v_dot: take(1),
            w_omega: take(1),
            w_omega_dot: take(1),
            slack_l1: take(1),
            slack_l2: take(1),
            freeze_cases: take(1),
            len: 0,
        };
        let len = k;
        let common = Common { len, ..common };
        Layout {
            horizon,
            n_orca,
            n_cv,
            n_seg,
            n_seg_orca,
            n_ll,
            n_coll,
            n_init,
            n_step,
            n_x,
            common,
            n_p: len + STAGE_PARAMS * horizon + horizon * n_orca * (n_orca * CASE_FLAGS + 2 * n_ll),
        }
    }

    /// Index of robot state `x_t` (t in 0..=K).
    pub fn x(&self, t: usize) -> usize {
        if t == 0 {
            0
        } else {
            self.n_init + (t - 1) * self.n_step + self.n_step - NX_ROBOT - NH * self.n_orca
        }
    }
    /// Index of human state `h_t^j` (t in 0..=K).
    pub fn h(&self, j: usize, t: usize) -> usize {
        if t == 0 {
            NX_ROBOT + NH * j
        } else {
            self.x(t) + NX_ROBOT + NH * j
        }
    }
    /// Index of input `u_t` (t in 0..K).
    pub fn u(&self, t: usize) -> usize {
        self.n_init + t * self.n_step
    }
    /// Index of slack `xi_t^j`.
    pub fn xi(&self, j: usize, t: usize) -> usize {
        self.u(t) + NU + j * (1 + self.n_ll)
    }
    /// Index of the first multiplier `lambda_t^j[0]`.
    pub fn lam(&self, j: usize, t: usize) -> usize {
        self.xi(j, t) + 1
    }
    /// Index of the first clearance slack of step t+1 (t in 0..K).
    pub fn sigma(&self, t: usize) -> usize {
        self.u(t) + NU + self.n_orca * (1 + self.n_ll)
    }
    /// Parameters per ORCA human slot, its lower-level segments included.
    pub fn orca_slot_len(&self) -> usize {
        ORCA_SLOT_PARAMS + HSEG_PARAMS * self.n_seg_orca
    }
    /// Offset of ORCA human slot j's parameters.
    pub fn p_orca(&self, j: usize) -> usize {
        self.common.orca_slots + self.orca_slot_len() * j
    }
    /// Offset of lower-level segment s of ORCA human slot j
    /// (`a (2), b (2), active`).
    pub fn p_orca_seg(&self, j: usize, s: usize) -> usize {
        self.p_orca(j) + ORCA_SLOT_PARAMS + HSEG_PARAMS * s
    }
    /// Offset of constant-velocity slot k's parameters.
    pub fn p_cv(&self, k: usize) -> usize {
        self.common.cv_slots + CV_SLOT_PARAMS * k
    }
    /// Offset of segment slot s's parameters.
    pub fn p_seg(&self, s: usize) -> usize {
        self.common.seg_slots + SEG_SLOT_PARAMS * s
    }
    /// Offset of step t's parameters (t in 0..K).
    pub fn p_stage(&self, t: usize) -> usize {
        self.common.len + STAGE_PARAMS * t
    }

    /// Offset of the frozen case flags of ORCA human j's agent lines at step
    /// t: line `k` (0 = robot, then the other humans in slot order) has its
    /// [`CASE_FLAGS`] flags at `p_case(j, t) + CASE_FLAGS * k`.
    pub fn p_case(&self, j: usize, t: usize) -> usize {
        self.common.len + STAGE_PARAMS * self.horizon + (t * self.n_orca + j) * self.freeze_len()
    }

    /// Offset of the frozen active-set flags of ORCA human j at step t:
    /// lower-level constraint `i` has `(frozen, active)` at
    /// `p_active(j, t) + 2 i`.
    pub fn p_active(&self, j: usize, t: usize) -> usize {
        self.p_case(j, t) + self.n_orca * CASE_FLAGS
    }

    /// Size of the frozen-case block of one (human, step).
    pub fn freeze_len(&self) -> usize {
        self.n_orca * CASE_FLAGS + 2 * self.n_ll
    }

    /// Size of the robot stage kernel's local variable vector:
    /// `[x_t, u_t, x_{t+1}, (h_{t+1}^j) for each ORCA human j, sigma]`.
    pub fn stage_local_len(&self) -> usize {
        2 * NX_ROBOT + NU + NH * self.n_orca + self.n_coll
    }

    /// The global indices of the robot stage kernel's local variables at step t.
    pub fn stage_var_map(&self, t: usize) -> Vec<usize> {
        let mut m = Vec::with_capacity(self.stage_local_len());
        m.extend(self.x(t)..self.x(t) + NX_ROBOT);
        m.extend(self.u(t)..self.u(t) + NU);
        m.extend(self.x(t + 1)..self.x(t + 1) + NX_ROBOT);
        for j in 0..self.n_orca {
            m.extend(self.h(j, t + 1)..self.h(j, t + 1) + NH);
        }
        m.extend(self.sigma(t)..self.sigma(t) + self.n_coll);
        m
    }

    /// The global indices of the robot stage kernel's local parameters at
    /// step t: the common block, then step t's block.
    pub fn stage_par_map(&self, t: usize) -> Vec<usize> {
        let mut m: Vec<usize> = (0..self.common.len).collect();
        m.extend(self.p_stage(t)..self.p_stage(t) + STAGE_PARAMS);
        m
    }

    /// Size of the human kernel's local variable vector:
    /// `[x_t, h_t^j, h_{t+1}^j, xi_t^j, lambda_t^j, (h_t^k) for each other ORCA human k]`.
    pub fn human_local_len(&self) -> usize {
        NX_ROBOT + 2 * NH + 1 + self.n_ll + NH * self.n_orca.saturating_sub(1)
    }

    /// The other ORCA humans of human j, in slot order.
    pub fn others(&self, j: usize) -> impl Iterator<Item = usize> {
        (0..self.n_orca).filter(move |&k| k != j)
    }

    /// The global indices of the human kernel's local variables for ORCA
    /// human j at step t.
    pub fn human_var_map(&self, j: usize, t: usize) -> Vec<usize> {
        let mut m = Vec::with_capacity(self.human_local_len());
        m.extend(self.x(t)..self.x(t) + NX_ROBOT);
        m.extend(self.h(j, t)..self.h(j, t) + NH);
        m.extend(self.h(j, t + 1)..self.h(j, t + 1) + NH);
        m.push(self.xi(j, t));
        m.extend(self.lam(j, t)..self.lam(j, t) + self.n_ll);
        for k in self.others(j) {
            m.extend(self.h(k, t)..self.h(k, t) + NH);
        }
        m
    }

    /// The global indices of the human kernel's local parameters for ORCA
    /// human j at step t: the common block with the ORCA slots reordered so
    /// that slot 0 is human j and slots 1.. are the others in order, then the
    /// frozen case flags of (j, t) (local offset `common.len`).
    pub fn human_par_map(&self, j: usize, t: usize) -> Vec<usize> {
        let mut m: Vec<usize> = (0..self.common.len).collect();
        let order: Vec<usize> = std::iter::once(j).chain(self.others(j)).collect();
        for (local, &global) in order.iter().enumerate() {
            for f in 0..self.orca_slot_len() {
                m[self.p_orca(local) + f] = self.p_orca(global) + f;
            }
        }
        let q = self.p_case(j, t);
        m.extend(q..q + self.freeze_len());
        m
    }

    /// The global indices of the initial kernel's variables `[x_0, h_0^j]`.
    pub fn init_var_map(&self) -> Vec<usize> {
        (0..self.n_init).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_variable_has_exactly_one_home() {
        for (k, no, ncv, ns) in [(8, 2, 4, 8), (3, 1, 0, 0), (5, 0, 6, 2), (4, 3, 1, 1)] {
            let l = Layout::from_sizes(k, no, ncv, ns, 2);
            let mut seen = vec![0u32; l.n_x];
            for i in l.init_var_map() {
                seen[i] += 1;
            }
            for t in 0..k {
                let m = l.stage_var_map(t);
                assert_eq!(m.len(), l.stage_local_len());
                // the robot stage owns u_t, x_{t+1}, sigma
                for &i in m[NX_ROBOT..NX_ROBOT + NU + NX_ROBOT]
                    .iter()
                    .chain(&m[m.len() - l.n_coll..])
                {
                    seen[i] += 1;
                }
                // human j's kernel owns h_{t+1}^j, xi, lambda
                for j in 0..no {
                    let h = l.human_var_map(j, t);
                    assert_eq!(h.len(), l.human_local_len());
                    for &i in &h[NX_ROBOT + NH..NX_ROBOT + 2 * NH + 1 + l.n_ll] {
                        seen[i] += 1;
                    }
                }
            }
            assert!(
                seen.iter().all(|&c| c == 1),
                "{k} {no} {ncv} {ns}: {seen:?}"
            );
            assert_eq!(l.x(k) + NX_ROBOT + NH * no, l.n_x);
        }
    }

    #[test]
    fn human_par_map_puts_self_first() {
        let l = Layout::from_sizes(4, 3, 1, 2, 1);
        let m = l.human_par_map(1, 2);
        assert_eq!(m.len(), l.common.len + l.freeze_len());
        assert_eq!(m[l.common.len], l.p_case(1, 2));
        assert_eq!(l.p_case(2, 3) + 3 * CASE_FLAGS + 2 * l.n_ll, l.n_p);
        assert_eq!(m[l.p_orca(0)], l.p_orca(1));
        // the lower-level segments travel with their human
        assert_eq!(m[l.p_orca_seg(0, 0) + 4], l.p_orca_seg(1, 0) + 4);
        assert_eq!(l.orca_slot_len(), ORCA_SLOT_PARAMS + HSEG_PARAMS);
        assert_eq!(m[l.p_orca(1)], l.p_orca(0));
        assert_eq!(m[l.p_orca(2) + 3], l.p_orca(2) + 3);
        assert_eq!(m[l.common.tau_relax], l.common.tau_relax);
    }
}
