# The built-in comparison matrix's test-half row noise_0.1_ke_5000 as a scenario of its own
# (paper_6_1's impedance m_d = 1, b_d = 400; f_d = 5 N on 5000 N/m, 0.1 N of sensor noise,
# the matrix's noise seed 0 + row 23), with Seraji1997 at the gains tuned on the training
# half (docs/comparison_tuned_gains.yaml). AVIC's IAE there is 2.1x Seraji1997's; why no
# AVIC of Eq. 12 (k_d = 0) reaches 1.1x: docs/robust_avic.md, "Stop 26".
#   avic-drake run docs/noise_0.1_ke_5000.yaml
description: "Comparison row noise_0.1_ke_5000: f_d 5 N on 5000 N/m, 0.1 N noise; IC, AVIC, Seraji1997"
duration: 4.0
random_seed: 23
sensor: {noise_std: 0.1}
environment:
  desired_force: {times: [0.0], values: [5.0]}
  stiffness: {times: [0.0], values: [5000.0]}
controllers:
  - !ConstantImpedance {name: IC}
  - !AdaptiveVariableImpedance {name: AVIC}
  - !SerajiIndirectAdaptive
    name: Seraji1997
    forgetting: 0.98
    impedance: {mass: 1.0, damping: 400.0, stiffness: 21147.425268811283}
