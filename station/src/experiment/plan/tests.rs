use super::*;

fn volts(p: &Plan) -> Vec<f64> {
    p.setpoints
        .iter()
        .filter_map(|s| match s.action {
            Action::Voltage(v) => Some(f64::from(v)),
            Action::Reference(_) | Action::Excite(_) => None,
        })
        .collect()
}

#[test]
fn staircase_is_the_lab_steps_both_ways_with_rests() {
    let p = Plan::new(PlanKind::Staircase, 6.0);
    let v = volts(&p);
    let levels: Vec<f64> = v.iter().copied().filter(|v| *v != 0.0).collect();
    assert_eq!(levels.len(), 48, "24 levels of 0.25 V each way");
    assert_eq!(levels[0], 0.25);
    assert_eq!(levels[23], 6.0);
    assert_eq!(levels[24], -0.25);
    assert_eq!(levels[47], -6.0);
    // Every level is followed by a rest at 0 V.
    assert!(v.chunks(2).all(|c| c[0] != 0.0 && c[1] == 0.0));
    assert!((p.duration_s - 48.0 * (STAIR_HOLD_S + STAIR_REST_S)).abs() < 1e-9);
    assert!(p.open_loop());
    // Each level may end early once steady, never before 1.5 s; rests are fixed.
    assert!(
        p.setpoints.iter().all(|s| s.until_steady_s.is_some() == matches!(s.action, Action::Voltage(v) if v != 0.0))
    );
    // The lab's motor-1 voltages are all on the staircase.
    for lab in [2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5] {
        assert!(levels.contains(&lab), "{lab}");
    }
}

#[test]
fn a_lower_maximum_stops_the_staircase_there_and_never_exceeds_it() {
    let p = Plan::new(PlanKind::Staircase, 3.5);
    assert_eq!(volts(&p).iter().copied().fold(0.0, f64::max), 3.5);
    let within = |p: &Plan, max: f32| {
        p.setpoints.iter().all(|s| {
            let (lo, hi) = s.action.range();
            lo >= -max - 1e-6 && hi <= max + 1e-6
        })
    };
    for kind in PlanKind::ALL {
        for robot in [3, 4] {
            let p = Plan::for_robot(kind, 4.0, robot);
            if !p.open_loop() {
                continue;
            }
            assert!(within(&p, 4.0), "{kind}");
            assert!(p.trace().iter().all(|[_, v]| v.abs() <= 4.0 + 1e-6), "{kind}: as generated");
            let p = Plan::for_robot(kind, 60.0, robot);
            assert!(within(&p, 6.0), "{kind}: clamped to the driver");
        }
    }
}

#[test]
fn ramp_moves_slowly_enough_to_count_as_held_both_ways() {
    let p = Plan::new(PlanKind::Ramp, 6.0);
    let v = volts(&p);
    assert_eq!(v.iter().copied().fold(0.0, f64::max), 3.0);
    assert_eq!(v.iter().copied().fold(0.0, f64::min), -3.0);
    // Per 10 ms tick the voltage changes by rate·0.01 s, well under the 0.25 V "held" bound.
    assert!(v.windows(2).all(|w| (w[1] - w[0]).abs() <= RAMP_RATE_V_S * UPDATE_S + 1e-6));
    assert!((p.duration_s - 2.0 * (2.0 * 3.0 / RAMP_RATE_V_S + UPDATE_S + STAIR_REST_S)).abs() < 1e-6);
}

#[test]
fn prbs_switches_between_two_levels_around_the_working_point_both_ways() {
    let p = Plan::for_robot(PlanKind::Prbs, 6.0, 3);
    let v = volts(&p);
    let fwd: Vec<f64> = v.iter().copied().filter(|v| *v > 0.0).collect();
    let mut levels: Vec<f64> = fwd.clone();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    assert_eq!(levels, [2.1_f64, 3.6, 5.1].map(|x| f64::from(x as f32)));
    assert!(v.iter().any(|x| *x < -5.0));
    let highs = fwd.iter().filter(|x| **x > 4.0).count();
    assert!((30..=50).contains(&highs), "balanced: {highs} of {PRBS_BITS}");
}

#[test]
fn chirp_sweeps_to_5_hz_and_step_response_is_closed_loop() {
    let p = Plan::for_robot(PlanKind::Chirp, 6.0, 3);
    assert!(!p.on_robot);
    assert!((p.duration_s - 2.0 * (1.0 + CHIRP_S + STAIR_REST_S)).abs() < 1e-6);
    let v = volts(&p);
    assert!(v.iter().copied().fold(0.0, f64::max) > 5.0 && v.iter().copied().fold(0.0, f64::min) < -5.0);
    let s = Plan::new(PlanKind::StepResponse, 6.0);
    assert!(!s.open_loop());
    assert_eq!(s.setpoints.len(), 6);
    assert_eq!(s.at(4.0).map(|s| s.action), Some(Action::Reference(4.0)));
    assert_eq!(s.duration_s, 18.0);
}

/// On a v4 robot a chirp, PRBS or multisine is one `Excite` a direction, about the same
/// working point as the laptop's; on a v3 robot it is the laptop's levels, and each says so.
#[test]
fn a_v4_robot_generates_the_excitation_itself_and_an_older_one_gets_levels() {
    for kind in [PlanKind::Chirp, PlanKind::Prbs, PlanKind::Multisine] {
        let p = Plan::new(kind, 6.0);
        assert!(p.on_robot && p.open_loop(), "{kind}");
        let excites: Vec<Excitation> = p
            .setpoints
            .iter()
            .filter_map(|s| match s.action {
                Action::Excite(e) => Some(e),
                _ => None,
            })
            .collect();
        assert_eq!(excites.len(), 2, "{kind}: forward and reverse");
        assert_eq!((excites[0].offset_v, excites[0].amplitude_v), (3.6, 1.5));
        assert_eq!(excites[1].offset_v, -3.6);
        assert!(excites.iter().all(|e| protocol::Limits::FIRMWARE.excitation_ok(e)), "{kind}");
        assert!((p.duration_s - 2.0 * (1.0 + f64::from(ROBOT_S) + STAIR_REST_S)).abs() < 1e-6, "{kind}");
        let said = p.side_sentence(4).unwrap_or_default();
        assert!(said.starts_with(&format!("robot-side {kind}")) && said.contains("10 ms"), "{said}");

        let old = p.adapted_to(3);
        assert!(!old.on_robot && old.setpoints.iter().all(|s| !matches!(s.action, Action::Excite(_))));
        assert!(old.setpoints.len() > 150, "{kind}: levels every 50 ms (a PRBS bit every 0.2 s)");
        let said = old.side_sentence(3).unwrap_or_default();
        assert!(said.starts_with(&format!("laptop-side {kind}: the robot speaks protocol v3")), "{said}");
        // A v2 robot (open loop, no line follower) the same way.
        let v2 = Plan::new(kind, 6.0).adapted_to(2);
        assert!(!v2.on_robot && v2.setpoints.iter().all(|s| !matches!(s.action, Action::Excite(_))));
        let said = v2.side_sentence(2).unwrap_or_default();
        assert!(said.starts_with(&format!("laptop-side {kind}: the robot speaks protocol v2")), "{said}");
    }
    assert_eq!(Plan::new(PlanKind::Ramp, 6.0).side_sentence(4), None);
    assert!(!Plan::new(PlanKind::FrfPair, 6.0).on_robot);
    // The preview draws what the generator will apply: the chirp's sine, tick by tick.
    let trace = Plan::new(PlanKind::Chirp, 6.0).trace();
    let during: Vec<f64> = trace.iter().filter(|[t, _]| (1.0..41.0).contains(t)).map(|[_, v]| *v).collect();
    assert!(during.len() >= 3999, "{}", during.len());
    assert!(during.iter().all(|v| (2.1 - 1e-6..=5.1 + 1e-6).contains(v)));
    assert!(during.iter().any(|v| *v > 5.0) && during.iter().any(|v| *v < 2.2));
    // The laptop's multisine is the generator's own signal at the laptop's pace.
    let m = Plan::for_robot(PlanKind::Multisine, 6.0, 2);
    assert_eq!(m.phases[0].0, "multisine forward");
    assert!((m.duration_s - 2.0 * (1.0 + MULTISINE_S + STAIR_REST_S)).abs() < 1e-6, "{}", m.duration_s);
}

#[test]
fn frf_pair_runs_the_same_prbs_at_two_amplitudes_about_one_point() {
    let p = Plan::new(PlanKind::FrfPair, 6.0);
    let names: Vec<&str> = p.phases.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["frf-pair small", "frf-pair large"]);
    let levels = |phase: usize| {
        let mut v: Vec<f64> = p
            .setpoints
            .iter()
            .filter(|s| s.phase == phase)
            .filter_map(|s| match s.action {
                Action::Voltage(v) => Some(f64::from(v)),
                Action::Reference(_) | Action::Excite(_) => None,
            })
            .collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    assert_eq!(levels(0), [0.0, 2.1, 3.0, 3.9].map(|x: f64| f64::from(x as f32)));
    assert_eq!(levels(1), [0.0, 0.3, 3.0, 5.7].map(|x: f64| f64::from(x as f32)));
    assert!((p.duration_s - 2.0 * (1.0 + PRBS_BITS as f64 * PRBS_BIT_S + STAIR_REST_S)).abs() < 1e-6);
}

#[test]
fn lab_runs_its_three_parts_within_five_minutes() {
    let p = Plan::new(PlanKind::Lab, 6.0);
    let names: Vec<&str> = p.phases.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        ["staircase forward", "staircase reverse", "ramp forward", "ramp reverse", "prbs forward", "prbs reverse"]
    );
    assert!(p.duration_s <= 300.0, "{}", p.duration_s);
    assert_eq!(p.phase_at(p.phases[2].1 + 0.1), "ramp forward");
    assert!(p.setpoints.windows(2).all(|w| w[0].t_s <= w[1].t_s));
    assert_eq!("Step-Response".parse::<PlanKind>(), Ok(PlanKind::StepResponse));
    assert!("walk".parse::<PlanKind>().unwrap_err().to_string().contains("not a plan"));
}

/// The preview's trace is the plan's steps with no point twice in a row: a zero-length
/// segment has no direction, and egui's tessellator drew the step-response preview as a
/// slanted band from it.
#[test]
fn the_trace_is_steps_without_a_repeated_point() {
    for kind in PlanKind::ALL {
        let t = Plan::new(kind, 6.0).trace();
        assert!(t.windows(2).all(|w| w[0] != w[1]), "{kind}: {t:?}");
        assert!(t.windows(2).all(|w| w[1][0] >= w[0][0]), "{kind}: time runs forward");
    }
    let steps = Plan::new(PlanKind::StepResponse, 6.0).trace();
    assert_eq!(steps[..4], [[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [6.0, 4.0]]);
}
