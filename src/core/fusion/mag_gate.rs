//! Magnetic disturbance detection for the heading correction: is the field the one the
//! heading was referenced to?
//!
//! The logic follows VQF's (Laidig & Seel, "VQF: Highly accurate IMU orientation
//! estimation with bias estimation and magnetic disturbance rejection", Information
//! Fusion 91, 2023, section 3.4), written for this filter:
//! - the field's norm and dip (against the current tilt) are low-passed over
//!   [`CURRENT_TAU_S`] and compared with a *reference*; outside the tolerances the field
//!   is disturbed, and it counts as undisturbed again after [`MIN_UNDISTURBED_S`] inside;
//! - while undisturbed the reference follows the field slowly (`ref_tau_s`): a
//!   calibration that is not perfect moves norm and dip with the orientation (BROAD's
//!   undisturbed trials: +-5 %, +-3 deg), which is not a disturbance;
//! - a *candidate* reference follows the field all the time and restarts whenever the
//!   field leaves it. A candidate that held for `new_time_s` of rotation (at least
//!   [`NEW_MIN_RATE_RAD_S`]) replaces a reference the field has left: a homogeneous
//!   new field keeps its norm and dip while the body turns, a magnet carried along
//!   does not;
//! - a reference taken from one sample (the first, or the first after the tilt was
//!   found wrong) is provisional until the field has stayed inside it for
//!   [`NEW_FIRST_TIME_S`]; a candidate replaces a provisional reference after that time
//!   of rotation rather than `new_time_s`, as VQF's magNewFirstTime (a phone swung by a
//!   magnet at the start: the true field was rejected for the 60 s time-out, 43.9 deg
//!   against 10.3 for VQF; session 10);
//! - a disturbed field is not used for `reject_timeout_s`; after that it is used with
//!   its noise raised by [`REJECTION_FACTOR`] (a gyro-only heading would drift without
//!   bound). The time-out budget recovers at [`REJECTION_FACTOR`] times the rate it was
//!   spent while the field is undisturbed. It **starts spent**, as VQF's state does
//!   (its reset sets magRejectT to magMaxRejectionTime): at the start nothing shows that
//!   the reference, one sample's, is the room's field and not a disturbance, so a field
//!   that disagrees with it is used at the reduced weight at once, not left out for the
//!   whole time-out while the gyro's heading drifts; undisturbed time earns the budget
//!   (session 18, docs/fusion.md);
//! - after the time-out, a disturbed field whose norm no place on Earth has
//!   ([`EARTH_FIELD_T`]) stays out: it is a magnet's, not a moved reference's.
//!
//! The dip is compared through its sine (monotonic on [-90, 90] deg), so a sample
//! costs no trigonometry.

/// Time constant of the low-pass of the current norm and dip, s (VQF's magCurrentTau).
pub const CURRENT_TAU_S: f64 = 0.05;
/// Time inside the tolerances before a disturbance is over, s (magMinUndisturbedTime).
pub const MIN_UNDISTURBED_S: f64 = 0.5;
/// Smallest rotation rate at which a candidate field accumulates time, rad/s (20 deg/s,
/// magNewMinGyr).
pub const NEW_MIN_RATE_RAD_S: f64 = 0.349_065_850_398_865_9;
/// Time a provisional reference (one sample's) must be confirmed by, and after which a
/// candidate replaces it, s (VQF's magNewFirstTime). Like a candidate's, the
/// confirmation counts only while the body turns at [`NEW_MIN_RATE_RAD_S`] or more: a
/// field that stays the same while the body is still shows nothing of whether it is the
/// room's or a disturbance beside the body, or a reading that has not changed at all
/// (session 14: two iPhone 5 trials start with the field frozen, one reading for 5 to
/// 9 s while the phone lies still and then turns; that reading was confirmed and kept
/// as the reference: 19.2 -> 14.5 and 17.6 -> 13.0 deg. On every dataset no trial is
/// worse by more than 0.02 deg; 9D means Nexus 5 9.42 -> 9.39, iPhone 5 17.98 ->
/// 17.75, the rest unchanged).
pub const NEW_FIRST_TIME_S: f64 = 5.0;
/// After the time-out a disturbed field is used with its noise density times this
/// (the gain about halved), and undisturbed time refills the budget this much faster.
pub const REJECTION_FACTOR: f64 = 2.0;

/// Norms of the geomagnetic field at the Earth's surface, T: 22 to 67 uT (World
/// Magnetic Model 2020, total intensity), with 5 % on each side for a calibration's
/// scale error. A disturbed field outside it is not used after the time-out either.
pub const EARTH_FIELD_T: (f64, f64) = (22e-6 * 0.95, 67e-6 * 1.05);

/// Parameters; tolerances of 0 switch their test off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagGateParams {
    /// Largest relative change of the field norm from the reference. Range [0, 10].
    pub norm_tolerance: f64,
    /// Largest change of the dip angle from the reference, rad. Range [0, pi/2].
    pub dip_tolerance_rad: f64,
    /// Time constant with which the reference (and the candidate) follow the field, s.
    /// Range [0, inf); 0: the reference does not follow.
    pub ref_tau_s: f64,
    /// Rotation time a candidate must hold before it becomes the reference, s.
    pub new_time_s: f64,
    /// Longest time a disturbed field is left out entirely, s.
    pub reject_timeout_s: f64,
}

/// What to do with the sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MagUse {
    /// Leave it out.
    Reject,
    /// Use it, with the heading noise density scaled by this factor.
    Use(f64),
}

/// Norm (T) and sine of the dip of a field.
#[derive(Debug, Clone, Copy, PartialEq)]
struct NormDip {
    norm: f64,
    sin_dip: f64,
}

impl NormDip {
    fn follow(&mut self, to: &NormDip, k: f64) {
        self.norm += (to.norm - self.norm) * k;
        self.sin_dip += (to.sin_dip - self.sin_dip) * k;
    }
}

#[derive(Debug, Clone)]
pub struct MagGate {
    p: MagGateParams,
    /// cos and sin of the dip tolerance.
    tol_cs: (f64, f64),
    current: Option<NormDip>,
    reference: Option<NormDip>,
    candidate: Option<NormDip>,
    candidate_s: f64,
    undisturbed_s: f64,
    disturbed: bool,
    rejected_s: f64,
    /// The reference is one sample's, not yet confirmed ([`NEW_FIRST_TIME_S`]).
    provisional: bool,
    /// Time the field has been inside a provisional reference, s.
    confirmed_s: f64,
    /// A candidate replaced a provisional reference (for [`MagGate::take_replaced_provisional`]).
    replaced_provisional: bool,
}

impl MagGate {
    pub fn new(p: MagGateParams) -> Self {
        MagGate {
            p,
            tol_cs: (p.dip_tolerance_rad.cos(), p.dip_tolerance_rad.sin()),
            current: None,
            reference: None,
            candidate: None,
            candidate_s: 0.0,
            undisturbed_s: 0.0,
            disturbed: false,
            // Spent: the budget is earned by undisturbed time (module header).
            rejected_s: p.reject_timeout_s,
            provisional: false,
            confirmed_s: 0.0,
            replaced_provisional: false,
        }
    }

    /// Takes this field as the reference (the filter's heading was just set from it):
    /// provisional until the field confirms it.
    pub fn set_reference(&mut self, norm_t: f64, sin_dip: f64) {
        self.adopt(norm_t, sin_dip);
        self.provisional = true;
        self.confirmed_s = 0.0;
    }

    /// Whether a candidate replaced a provisional reference since the last call: the
    /// heading taken from that one sample was a disturbed field's.
    pub fn take_replaced_provisional(&mut self) -> bool {
        std::mem::take(&mut self.replaced_provisional)
    }

    fn adopt(&mut self, norm_t: f64, sin_dip: f64) {
        self.provisional = false;
        let f = NormDip {
            norm: norm_t,
            sin_dip,
        };
        self.reference = Some(f);
        self.current = Some(f);
        self.disturbed = false;
        self.undisturbed_s = MIN_UNDISTURBED_S;
    }

    /// Forgets the reference (its dip was measured with a wrong tilt): the next field is
    /// taken.
    pub fn clear_reference(&mut self) {
        self.reference = None;
        // Its low-passed dip was measured with that tilt as well.
        self.current = None;
        self.candidate = None;
    }

    /// The raw sample itself lies within the tolerances of the reference (true while
    /// there is none). `step` judges the low-passed field, which lets the first samples
    /// of a sudden disturbance by; a filter with a fast heading gain checks this too.
    pub fn raw_inside(&self, norm_t: f64, sin_dip: f64) -> bool {
        self.reference.is_none_or(|r| {
            self.inside(
                &r,
                &NormDip {
                    norm: norm_t,
                    sin_dip,
                },
            )
        })
    }

    /// The field is rejected as disturbed at the moment.
    pub fn disturbed(&self) -> bool {
        self.disturbed
    }

    fn inside(&self, r: &NormDip, f: &NormDip) -> bool {
        if self.p.norm_tolerance > 0.0 && (f.norm / r.norm - 1.0).abs() > self.p.norm_tolerance {
            return false;
        }
        if self.p.dip_tolerance_rad > 0.0 {
            // sin(d -+ tol) from sin d (d in [-90, 90] deg, so cos d >= 0), clamped at
            // the poles.
            let (ct, st) = self.tol_cs;
            let rc = (1.0 - r.sin_dip * r.sin_dip).max(0.0).sqrt();
            let lo = if r.sin_dip < -ct {
                -1.0
            } else {
                r.sin_dip * ct - rc * st
            };
            let hi = if r.sin_dip > ct {
                1.0
            } else {
                r.sin_dip * ct + rc * st
            };
            if !(lo..=hi).contains(&f.sin_dip) {
                return false;
            }
        }
        true
    }

    /// One magnetometer sample: its norm (T), the sine of its dip against the current
    /// tilt, the body's rotation rate (rad/s) and the time since the last sample (s).
    pub fn step(&mut self, norm_t: f64, sin_dip: f64, rate_rad_s: f64, dt: f64) -> MagUse {
        let dt = dt.max(0.0);
        let raw = NormDip {
            norm: norm_t,
            sin_dip,
        };
        let cur = match self.current {
            Some(mut c) => {
                c.follow(&raw, dt / (CURRENT_TAU_S + dt));
                c
            }
            None => raw,
        };
        self.current = Some(cur);
        let k_ref = if self.p.ref_tau_s > 0.0 {
            dt / (self.p.ref_tau_s + dt)
        } else {
            0.0
        };
        match self.reference {
            None => self.set_reference(cur.norm, cur.sin_dip),
            Some(r) if self.inside(&r, &cur) => {
                self.undisturbed_s += dt;
                if self.provisional && rate_rad_s >= NEW_MIN_RATE_RAD_S {
                    self.confirmed_s += dt;
                    self.provisional = self.confirmed_s < NEW_FIRST_TIME_S;
                }
                if self.undisturbed_s >= MIN_UNDISTURBED_S {
                    self.disturbed = false;
                    if let Some(r) = self.reference.as_mut() {
                        r.follow(&cur, k_ref);
                    }
                }
            }
            Some(_) => {
                self.undisturbed_s = 0.0;
                self.disturbed = true;
            }
        }
        match self.candidate {
            Some(c) if self.inside(&c, &cur) => {
                if rate_rad_s >= NEW_MIN_RATE_RAD_S {
                    self.candidate_s += dt;
                }
                if let Some(c) = self.candidate.as_mut() {
                    c.follow(&cur, k_ref);
                }
                let need_s = if self.provisional {
                    NEW_FIRST_TIME_S.min(self.p.new_time_s)
                } else {
                    self.p.new_time_s
                };
                if self.disturbed && self.candidate_s >= need_s {
                    let c = self.candidate.unwrap_or(cur);
                    self.replaced_provisional = self.provisional;
                    self.adopt(c.norm, c.sin_dip);
                    self.current = Some(cur);
                }
            }
            _ => {
                self.candidate = Some(cur);
                self.candidate_s = 0.0;
            }
        }
        if !self.disturbed {
            self.rejected_s = (self.rejected_s - REJECTION_FACTOR * dt).max(0.0);
            MagUse::Use(1.0)
        } else if self.rejected_s < self.p.reject_timeout_s {
            self.rejected_s += dt;
            MagUse::Reject
        } else if !(EARTH_FIELD_T.0..=EARTH_FIELD_T.1).contains(&norm_t) {
            MagUse::Reject
        } else {
            MagUse::Use(REJECTION_FACTOR)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> MagGateParams {
        MagGateParams {
            norm_tolerance: 0.06,
            dip_tolerance_rad: 5f64.to_radians(),
            ref_tau_s: 20.0,
            new_time_s: 20.0,
            reject_timeout_s: 60.0,
        }
    }

    const N: f64 = 49e-6;
    fn s(dip_deg: f64) -> f64 {
        dip_deg.to_radians().sin()
    }

    /// A gate with its reference set and its time-out budget earned: the field
    /// undisturbed for half the time-out (the budget refills at twice the rate).
    fn earned(p: MagGateParams) -> MagGate {
        let mut g = MagGate::new(p);
        g.set_reference(N, s(65.0));
        let n = (p.reject_timeout_s / REJECTION_FACTOR / 0.01).ceil() as usize + 1;
        for _ in 0..n {
            assert_eq!(g.step(N, s(65.0), 0.0, 0.01), MagUse::Use(1.0));
        }
        g
    }

    #[test]
    fn a_magnet_is_rejected_and_the_field_used_again_after_it() {
        let mut g = earned(params());
        let dt = 0.01;
        assert_eq!(g.step(N, s(65.0), 0.0, dt), MagUse::Use(1.0));
        // 10 % stronger: rejected (after the current value's low-pass has moved).
        let uses: Vec<MagUse> = (0..100)
            .map(|_| g.step(1.1 * N, s(65.0), 0.0, dt))
            .collect();
        assert_eq!(uses.last(), Some(&MagUse::Reject));
        assert!(g.disturbed());
        // 8 deg steeper: rejected as well.
        let uses: Vec<MagUse> = (0..100).map(|_| g.step(N, s(73.0), 0.0, dt)).collect();
        assert_eq!(uses.last(), Some(&MagUse::Reject));
        // Back: used again once it has stayed inside for the minimum time.
        let uses: Vec<MagUse> = (0..100).map(|_| g.step(N, s(65.0), 0.0, dt)).collect();
        assert_eq!(uses.last(), Some(&MagUse::Use(1.0)));
        assert!(!g.disturbed());
    }

    #[test]
    fn the_reference_follows_a_slow_change_but_not_a_jump() {
        let mut g = MagGate::new(params());
        g.set_reference(N, s(65.0));
        let dt = 0.01;
        // 5 % over 100 s: within the tolerance at every moment since the reference
        // follows; it ends near the new value.
        for i in 0..10_000 {
            let n = N * (1.0 + 0.05 * i as f64 / 10_000.0);
            assert_eq!(g.step(n, s(65.0), 0.0, dt), MagUse::Use(1.0), "sample {i}");
        }
        let r = g.reference.unwrap();
        assert!((r.norm / N - 1.05).abs() < 0.01, "reference {}", r.norm / N);
    }

    #[test]
    fn a_new_homogeneous_field_is_adopted_only_while_turning() {
        let dt = 0.01;
        for (rate, adopted) in [(0.0, false), (1.0, true)] {
            let mut g = MagGate::new(MagGateParams {
                reject_timeout_s: 1e9,
                ..params()
            });
            g.set_reference(N, s(65.0));
            let mut last = MagUse::Reject;
            for _ in 0..2_500 {
                last = g.step(0.8 * N, s(60.0), rate, dt);
            }
            assert_eq!(last == MagUse::Use(1.0), adopted, "rate {rate}");
        }
    }

    /// A reference from one sample (a magnet by the board at the start) gives way to the
    /// field after `NEW_FIRST_TIME_S` of rotation and says so; one the field confirmed
    /// for that long gives way only after `new_time_s`.
    #[test]
    fn a_provisional_reference_gives_way_sooner() {
        let dt = 0.01;
        // (seconds inside the reference first, expected adoption time of the new field)
        for (confirm_s, expect_s) in [(0.0, NEW_FIRST_TIME_S), (6.0, 20.0)] {
            let mut g = MagGate::new(MagGateParams {
                reject_timeout_s: 1e9,
                ..params()
            });
            g.set_reference(2.0 * N, s(40.0));
            for _ in 0..(confirm_s / dt) as usize {
                assert_eq!(g.step(2.0 * N, s(40.0), 1.0, dt), MagUse::Use(1.0));
            }
            let mut adopted_s = None;
            for i in 0..3_000 {
                if g.step(N, s(65.0), 1.0, dt) == MagUse::Use(1.0) {
                    adopted_s = Some(i as f64 * dt);
                    break;
                }
            }
            let t = adopted_s.expect("adopted");
            // Plus the current value's low-pass crossing over (the candidate restarts
            // while it moves): about 0.5 s.
            assert!(
                t >= expect_s && t < expect_s + 0.6,
                "confirmed {confirm_s} s: adopted after {t} s"
            );
            assert_eq!(g.take_replaced_provisional(), confirm_s == 0.0);
            assert!(!g.take_replaced_provisional(), "reported once");
        }
    }

    #[test]
    fn after_the_time_out_a_disturbed_field_is_used_with_less_weight() {
        let mut g = earned(MagGateParams {
            reject_timeout_s: 2.0,
            ..params()
        });
        let dt = 0.01;
        // 30 % stronger (64 uT, a field Earth has somewhere).
        let uses: Vec<MagUse> = (0..400)
            .map(|_| g.step(1.3 * N, s(65.0), 0.0, dt))
            .collect();
        assert_eq!(uses[100], MagUse::Reject);
        assert_eq!(uses[399], MagUse::Use(REJECTION_FACTOR));
    }

    /// The budget starts spent (VQF's reset state): a field that disagrees with the
    /// first sample's reference is used at once, at the reduced weight; undisturbed time
    /// earns the time-out.
    #[test]
    fn the_time_out_is_earned_by_undisturbed_time() {
        let mut g = MagGate::new(params());
        g.set_reference(N, s(65.0));
        let dt = 0.01;
        let uses: Vec<MagUse> = (0..100)
            .map(|_| g.step(1.1 * N, s(65.0), 0.0, dt))
            .collect();
        assert!(g.disturbed());
        assert_eq!(uses.last(), Some(&MagUse::Use(REJECTION_FACTOR)));
        // 30 s inside earn the whole 60 s time-out.
        for _ in 0..3000 {
            g.step(N, s(65.0), 0.0, dt);
        }
        let uses: Vec<MagUse> = (0..100)
            .map(|_| g.step(1.1 * N, s(65.0), 0.0, dt))
            .collect();
        assert!(g.disturbed());
        assert_eq!(uses.last(), Some(&MagUse::Reject));
    }

    /// After the time-out a disturbed field stronger than any on Earth (a magnet beside
    /// the sensor) stays out, and so does one weaker than any.
    #[test]
    fn a_field_no_place_on_earth_has_stays_out() {
        let mut g = MagGate::new(params());
        g.set_reference(N, s(65.0));
        let dt = 0.01;
        for (norm_t, expect) in [
            (2.0 * N, MagUse::Reject),
            (1.3 * N, MagUse::Use(REJECTION_FACTOR)),
            (0.3 * N, MagUse::Reject),
        ] {
            let uses: Vec<MagUse> = (0..100).map(|_| g.step(norm_t, s(65.0), 0.0, dt)).collect();
            assert!(g.disturbed(), "{norm_t}");
            assert_eq!(uses.last(), Some(&expect), "{norm_t}");
        }
    }
}
