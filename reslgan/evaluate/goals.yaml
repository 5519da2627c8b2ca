# The goals an evaluation is judged against: one table, read by the report's verdict block
# (reslgan.evaluate.report), the seed summary (reslgan.evaluate.aggregate.write_seed_summary) and quoted in the
# README. Each goal compares one column of a method's per-group row (summary row and headline row together,
# reslgan.evaluate.aggregate) with a threshold, or with a reference taken from the same group:
#   key         short name
#   label       what a person reads
#   column      the metric column (aggregate.SUMMARY_COLUMNS / HEADLINE_COLUMNS)
#   comparison  ">=" or "<="
#   threshold   a number, or
#   reference   {columns: [a, b], combine: max|min} (the same row's columns) or {method: M, column: c} (method M's
#               row of the same group), times an optional factor
#   goal        how the goal reads (the README and the tables quote it)
# The per-action CRA, lean and heading goals ask that a turn stay the same turn (walk, turn left, turn right and
# run each on its own, ``reslgan.evaluate.actions``; lean and heading: ``reslgan.evaluate.turns``).
# The style goals (overall SRA >= 0.90, pose-only >= 0.85; per style the seed summary asks
# SRA >= 0.80 and pose-only >= 0.70, see aggregate.PER_STYLE_GOALS).
#   unit        how the value is shown: "%" (a share, shown x 100), "cm" (metres, shown x 100), "m", "x", "°", ""
goals:
  - key: style
    label: style recognised (SRA)
    column: SRA
    comparison: ">="
    threshold: 0.90
    goal: "≥ 90 %"
    unit: "%"
  - key: style_pose
    label: style recognised by the pose-only judge
    column: SRA_pose
    comparison: ">="
    threshold: 0.85
    goal: "≥ 85 %"
    unit: "%"
  - key: action
    label: action kept (CRA)
    column: CRA
    comparison: ">="
    threshold: 0.90
    goal: "≥ 90 %"
    unit: "%"
  - key: fmd
    label: distance to real clips of the style (FMD)
    column: FMD
    comparison: "<="
    reference: {method: identity, column: FMD, factor: 0.25}
    goal: "≤ 25 % of identity's"
    unit: ""
  - key: path
    label: path kept (trajectory end error per 4 s)
    column: traj_end_err_m
    comparison: "<="
    threshold: 0.05
    goal: "≤ 5 cm"
    unit: "cm"
  - key: skating
    label: foot skating (share of frames)
    column: skating_ratio
    comparison: "<="
    reference: {columns: [skating_real, skating_input], combine: max}
    goal: "≤ max(real clips', input's)"
    unit: "%"
  - key: jitter
    label: jitter (× the input's)
    column: jitter_ratio
    comparison: "<="
    threshold: 1.2
    goal: "≤ 1.2 ×"
    unit: "x"
  - key: bones
    label: exported bone-length error
    column: export_bone_err_max
    comparison: "<="
    threshold: 1.0e-6
    goal: "≤ 1e-6 m"
    unit: "m"
  - key: contacts
    label: feet planted where the input's are (share of its planted frames)
    column: contacts_kept
    comparison: ">="
    threshold: 0.95
    goal: "≥ 95 %"
    unit: "%"
  - key: action_walk
    label: walks read as walks (CRA, walk windows)
    column: CRA_walk
    comparison: ">="
    threshold: 0.90
    goal: "≥ 90 %"
    unit: "%"
  - key: action_turn_left
    label: left turns read as left turns (CRA, turn-left windows)
    column: CRA_turn_left
    comparison: ">="
    threshold: 0.90
    goal: "≥ 90 %"
    unit: "%"
  - key: action_turn_right
    label: right turns read as right turns (CRA, turn-right windows)
    column: CRA_turn_right
    comparison: ">="
    threshold: 0.90
    goal: "≥ 90 %"
    unit: "%"
  - key: action_run
    label: runs read as runs (CRA, run windows)
    column: CRA_run
    comparison: ">="
    threshold: 0.90
    goal: "≥ 90 %"
    unit: "%"
  - key: lean
    label: lean into the curve kept (output's mean lean on turns / input's)
    column: lean_kept
    comparison: ">="
    threshold: 0.6
    goal: "≥ 0.6 ×"
    unit: "x"
  - key: lean_off
    label: lean on turns off the input's (mean, degrees)
    column: lean_off_deg
    comparison: "<="
    threshold: 1.0
    goal: "≤ 1°"
    unit: "°"
  - key: heading
    label: body heading off the input's (mean, degrees)
    column: heading_err_deg
    comparison: "<="
    threshold: 8.0
    goal: "≤ 8°"
    unit: "°"
  - key: posture_low
    label: posture change, least style (× the real style's)
    column: posture_share_min
    comparison: ">="
    threshold: 0.8
    goal: "≥ 0.8 ×"
    unit: "x"
  - key: posture_high
    label: posture change, most style (× the real style's)
    column: posture_share_max
    comparison: "<="
    threshold: 1.25
    goal: "≤ 1.25 ×"
    unit: "x"
  - key: posture_direction
    label: posture direction, worst style (cosine)
    column: posture_cos_min
    comparison: ">="
    threshold: 0.8
    goal: "≥ 0.8"
    unit: ""
