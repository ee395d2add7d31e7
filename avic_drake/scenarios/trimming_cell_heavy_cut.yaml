# trimming_cell under a heavy, slow cut whose tooth-passing ripple at the support pad is
# larger than the paper's ε = 0.8 N (issue 11, README "A cutting force whose ripple is
# larger than ε"): a single-flute (O-flute) Ø6 mm end mill, the usual tool for plastics, at
# 3000 rpm and 0.11 mm/tooth (feed 5.5 mm/s), 2.5 mm deep, 25 % radial immersion in PC/ABS.
# The 50 Hz tooth-passing force sits near the hinged panel's modes (~14 Hz at point 1, ~33 Hz
# at point 2 with the pad), so the panel passes it to the pad instead of absorbing it as it
# does the default cut's 400 Hz. Rigid panel, the same sequence and reference as
# trimming_cell. Controllers: IC; AVIC, the robust schedule with the cell's additions (a
# moving average on the force it acts on, whose zeros at every multiple of the tooth-passing
# frequency remove the ripple, b_PI >= b_d, the damping on the commanded velocity while the
# reference moves on, and T_d allowing for the pad's 10 ms lag); AVIC_paper, the paper's
# law as trimming_cell runs it, which chatters here.
description: "Trimming cell, heavy single-flute cut (50 Hz ripple > ε at the pad), 15 N holds"
duration: 19.0
environment: !TrimmingCell
  plant_config:
    time_step: 0.001
    discrete_contact_approximation: similar
    contact_model: hydroelastic_with_fallback
  support_elements:
    - robot: support_robot_1
      visits:
        - {support_point: support_point_1, surface_position_error: 0.006, hold_duration: 5.0}
        - {support_point: support_point_2, surface_position_error: 0.006, hold_duration: 5.0}
  supervisor:
    standoff: 0.030
    approach_speed: 0.020
    contact_threshold: 1.0
    hold_force: 15.0
    safety_force_limit: 45.0
  milling:
    enabled: true
    spindle_speed: 3000.0
    number_of_teeth: 1
    feed_per_tooth: 0.11
    axial_depth: 2.5
    start_time: 1.5
  visualization: {record: true, frames_per_second: 32.0}
controllers:
  - !ConstantImpedance
    name: IC
    impedance: {mass: 1.0, damping: 400.0, max_velocity: 0.05}
  - !AdaptiveVariableImpedance
    name: AVIC
    # The robust schedule (schedule: true, ε = max(0.16 f_d, 4 σ̂), hysteresis, 50-sample
    # dwell) plus the cell's force filter and PI damping floor (README).
    impedance: {mass: 1.0, damping: 400.0, max_velocity: 0.05}
    # 0: the moving average spans the cut's tooth-passing period (20 samples at 50 Hz; it
    # follows milling.spindle_speed and number_of_teeth, ripple_filter.tooth_window).
    force_filter_window: 0
    # The pad lags x_c by ~10 ms in contact: T_d allows for it. The reference moves on to
    # x̂_e after contact: damp the commanded velocity, not ė alone; with no ramp left to
    # reject, PI mode runs without the integral, which overshot f_d from below
    # (README "The reference that moves on, and the pad that lags x_c"; integral_ratio 0 is
    # the default since iteration 8, kept explicit here).
    robust: {pi_damping_fraction: 1.0, position_lag: 0.01, integral_ratio: 0.0}
    damp_reference_velocity: true
    # The estimator as measured for the cell (README): iteration 4's identified PI mode and
    # level fit are off (behind a 50 mm/s clamp the fast P loop only saturates), and the
    # contact gate and decrease bound keep their iteration-3 values.
    estimator: {contact_force: 0.05, max_decrease: 0.2, identified_tolerance: 0.0, level_window: 0.0}
  - !AdaptiveVariableImpedance
    name: AVIC_paper
    # The paper's absolute law, as in trimming_cell.
    schedule: false
    fuzzy: {error_range: 2.0, rate_range: 2000.0, output_range: 380.0}
    impedance: {mass: 1.0, damping: 400.0, max_velocity: 0.05, damping_floor: 10.0}
    pi: {kp: 20.0, ki: 2.0}
    switch: {threshold: 0.8, hysteresis: 0.0, min_dwell: 0}
