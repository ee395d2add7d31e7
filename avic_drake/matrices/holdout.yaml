# A hold-out matrix for `avic-drake compare holdout`: 40 scenarios of the same kinds as the
# default matrix at values no rule of the robust defaults was measured on (iteration 12,
# docs/comparison.md "A hold-out matrix"), reduced plant.
# Every scenario is the base scenario (paper_6_1: m_d = 1, b_d = 400, k_e = 500 N/m,
# f_d = 5 N, ideal sensor, 1 kHz) with its `set` assignments (`--set` paths;
# `controllers[*].` applies to every controller that has the field). Scenarios come in
# pairs of the same kind: the even index of a pair is in the training half (it tunes the
# baselines' own gains), the odd one in the test half (the reported table).
description: "hold-out: k_e 200..7e4 N/m and 10x steps, f_d 1..35 N and steps, b_d 10/30/100/1000, noise/delay/lag, curved surfaces 0.5-2 mm at 0.25-2 Hz on 500-1e4 N/m, +-5/20 mm offsets"
base: paper_6_1
duration: 4.0
seed: 0
training: even
controllers:
  - !ConstantImpedance {name: IC}
  - !AdaptiveVariableImpedance {name: AVIC}
  - !DuanAdaptiveImpedance {name: Duan2018}
  - !JungAdaptiveReference {name: Jung2004}
  - !SerajiIndirectAdaptive {name: Seraji1997}
tuning:
  - controller: Duan2018
    parameters:
      - {path: sigma, range: [1.0e-5, 8.0e-3], count: 8, log: true}
  - controller: Jung2004
    parameters:
      - {path: eta, range: [1.0e-5, 1.0e-2], count: 8, log: true}
  - controller: Seraji1997
    parameters:
      - {path: forgetting, values: [0.98, 0.995, 0.999]}
      - {path: impedance.stiffness, range: [200.0, 1.0e+5], count: 5, log: true}
scenarios:
  # Environment stiffness, constant.
  - {name: ke_200, set: ['environment.stiffness={times: [0.0], values: [200.0]}']}
  - {name: ke_1000, set: ['environment.stiffness={times: [0.0], values: [1000.0]}']}
  - {name: ke_30000, set: ['environment.stiffness={times: [0.0], values: [3.0e+4]}']}
  - {name: ke_70000, set: ['environment.stiffness={times: [0.0], values: [7.0e+4]}']}
  # 10x stiffness steps at 2 s.
  - {name: ke_step_up_200_2000, set: ['environment.stiffness={times: [0.0, 2.0], values: [200.0, 2000.0]}']}
  - {name: ke_step_up_1e4_1e5, set: ['environment.stiffness={times: [0.0, 2.0], values: [1.0e+4, 1.0e+5]}']}
  - {name: ke_step_down_2e4_2000, set: ['environment.stiffness={times: [0.0, 2.0], values: [2.0e+4, 2000.0]}']}
  - {name: ke_step_down_500_50, set: ['environment.stiffness={times: [0.0, 2.0], values: [500.0, 50.0]}']}
  # Desired force, constant and stepped.
  - {name: fd_3, set: ['environment.desired_force={times: [0.0], values: [3.0]}']}
  - {name: fd_35, set: ['environment.desired_force={times: [0.0], values: [35.0]}']}
  - {name: fd_10, set: ['environment.desired_force={times: [0.0], values: [10.0]}']}
  - {name: fd_step_10_2, set: ['environment.desired_force={times: [0.0, 2.0], values: [10.0, 2.0]}']}
  - {name: fd_step_3_30, set: ['environment.desired_force={times: [0.0, 2.0], values: [3.0, 30.0]}']}
  - {name: fd_step_8_24_8, set: ['environment.desired_force={times: [0.0, 1.5, 3.0], values: [8.0, 24.0, 8.0]}']}
  # Target damping b_d.
  - {name: bd_10_ke_5000, set: ['controllers[*].impedance.damping=10.0', 'environment.stiffness={times: [0.0], values: [5000.0]}']}
  - {name: bd_30_ke_200, set: ['controllers[*].impedance.damping=30.0', 'environment.stiffness={times: [0.0], values: [200.0]}']}
  - {name: bd_100_ke_2e4, set: ['controllers[*].impedance.damping=100.0', 'environment.stiffness={times: [0.0], values: [2.0e+4]}']}
  - {name: bd_1000_ke_500, set: ['controllers[*].impedance.damping=1000.0']}
  # Sensor noise [N] (seeded), delay [s], lag [s].
  - {name: noise_0.15_ke_1e4, set: ['sensor.noise_std=0.15', 'environment.stiffness={times: [0.0], values: [1.0e+4]}']}
  - {name: noise_0.25_ke_200, set: ['sensor.noise_std=0.25', 'environment.stiffness={times: [0.0], values: [200.0]}']}
  - {name: noise_0.05_ke_2e4, set: ['sensor.noise_std=0.05', 'environment.stiffness={times: [0.0], values: [2.0e+4]}']}
  - {name: noise_0.1_fd_1, set: ['sensor.noise_std=0.1', 'environment.desired_force={times: [0.0], values: [1.0]}']}
  - {name: delay_3ms_ke_5000, set: ['sensor.delay=0.003', 'environment.stiffness={times: [0.0], values: [5000.0]}']}
  - {name: delay_5ms_noise_0.1_ke_2000, set: ['sensor.delay=0.005', 'sensor.noise_std=0.1', 'environment.stiffness={times: [0.0], values: [2000.0]}']}
  - {name: lag_8ms_ke_1e4, set: ['sensor.lag_time_constant=0.008', 'environment.stiffness={times: [0.0], values: [1.0e+4]}']}
  - {name: lag_2ms_noise_0.2, set: ['sensor.lag_time_constant=0.002', 'sensor.noise_std=0.2']}
  # Curved surfaces x_e(t) = A sin(2 pi f t), unknown to the controller or known.
  - {name: curved_unknown_2mm_0.5hz, set: ['environment.surface={amplitude: 0.002, frequency: 0.5}', 'environment.reference_follows_surface=false']}
  - {name: curved_unknown_1mm_2hz, set: ['environment.surface={amplitude: 0.001, frequency: 2.0}', 'environment.reference_follows_surface=false']}
  - {name: curved_unknown_1mm_0.5hz_ke_2000, set: ['environment.surface={amplitude: 0.001, frequency: 0.5}', 'environment.reference_follows_surface=false', 'environment.stiffness={times: [0.0], values: [2000.0]}']}
  - {name: curved_unknown_1mm_1hz_ke_5000, set: ['environment.surface={amplitude: 0.001, frequency: 1.0}', 'environment.reference_follows_surface=false', 'environment.stiffness={times: [0.0], values: [5000.0]}']}
  - {name: curved_unknown_0.5mm_1hz_ke_10000, set: ['environment.surface={amplitude: 0.0005, frequency: 1.0}', 'environment.reference_follows_surface=false', 'environment.stiffness={times: [0.0], values: [1.0e+4]}']}
  - {name: curved_unknown_2mm_0.25hz_ke_2000, set: ['environment.surface={amplitude: 0.002, frequency: 0.25}', 'environment.reference_follows_surface=false', 'environment.stiffness={times: [0.0], values: [2000.0]}']}
  - {name: curved_known_2mm_1hz_ke_5000, set: ['environment.surface={amplitude: 0.002, frequency: 1.0}', 'environment.reference_follows_surface=true', 'environment.stiffness={times: [0.0], values: [5000.0]}']}
  - {name: curved_known_1mm_2hz, set: ['environment.surface={amplitude: 0.001, frequency: 2.0}', 'environment.reference_follows_surface=true']}
  # Error of the surface position the controller is given.
  - {name: offset_plus_5mm, set: ['environment.reference_offset=0.005']}
  - {name: offset_minus_5mm, set: ['environment.reference_offset=-0.005']}
  - {name: offset_plus_20mm, set: ['environment.reference_offset=0.02']}
  - {name: offset_minus_20mm, set: ['environment.reference_offset=-0.02']}
  - {name: offset_plus_5mm_ke_2e4, set: ['environment.reference_offset=0.005', 'environment.stiffness={times: [0.0], values: [2.0e+4]}']}
  - {name: offset_minus_5mm_ke_2e4, set: ['environment.reference_offset=-0.005', 'environment.stiffness={times: [0.0], values: [2.0e+4]}']}
