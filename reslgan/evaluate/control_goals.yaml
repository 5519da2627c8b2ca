# The style controls' goals (reslgan.evaluate.controls: walks and turns into every style with each control,
# against the full model's output), in the form of goals.yaml; their columns are the full model's walk+turn
# headline row's. The report shows them beside the controls' table, not in the verdict of goals.yaml.
goals:
  - key: posture_off
    label: "--posture-strength 0: posture kept (× the full model's)"
    column: posture0_posture
    comparison: "<="
    threshold: 0.1
    goal: "≤ 0.1 ×"
    unit: "x"
  - key: posture_off_dynamics
    label: "--posture-strength 0: dynamics kept"
    column: posture0_dynamics
    comparison: ">="
    threshold: 0.3
    goal: "≥ 0.3 ×"
    unit: "x"
  - key: dynamics_off
    label: "--dynamics-strength 0: dynamics kept"
    column: dynamics0_dynamics
    comparison: "<="
    threshold: 0.1
    goal: "≤ 0.1 ×"
    unit: "x"
  - key: dynamics_off_posture_low
    label: "--dynamics-strength 0: posture kept, at least"
    column: dynamics0_posture
    comparison: ">="
    threshold: 0.9
    goal: "≥ 0.9 ×"
    unit: "x"
  - key: dynamics_off_posture_high
    label: "--dynamics-strength 0: posture kept, at most"
    column: dynamics0_posture
    comparison: "<="
    threshold: 1.1
    goal: "≤ 1.1 ×"
    unit: "x"
  - key: parts_legs
    label: "--parts upper: legs moved relative to the hips (mean)"
    column: upper_legs_m
    comparison: "<="
    threshold: 0.01
    goal: "≤ 1 cm"
    unit: "cm"
  - key: parts_upper
    label: "--parts upper: upper body's change kept"
    column: upper_kept
    comparison: ">="
    threshold: 0.8
    goal: "≥ 0.8 ×"
    unit: "x"
  - key: mix
    label: "--mix old:0.5,tired:0.5 read as old or tired (windows)"
    column: mix_read
    comparison: ">="
    threshold: 0.9
    goal: "≥ 90 %"
    unit: "%"
  - key: half_low
    label: "--strength 0.5: posture change, at least (× the full model's)"
    column: half_posture
    comparison: ">="
    threshold: 0.35
    goal: "≥ 0.35 ×"
    unit: "x"
  - key: half_high
    label: "--strength 0.5: posture change, at most"
    column: half_posture
    comparison: "<="
    threshold: 0.65
    goal: "≤ 0.65 ×"
    unit: "x"
