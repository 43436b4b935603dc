# Shape-aware F/T localization ("beyond the paper", docs/plus.md), as a reusable subtree.
#
# Interface (keys as written here; the including file remaps them):
#   in:  footprint (Footprint: where the skin felt the object), min_z (float)
#   out: shape (the fitted rectangle or circle), center (Point2), grasp_z (float)
#   memory: /plus_memory (global: free space, contacts, outcomes of this run)
tree: localize_plus
description: >
  Tool-down posture, then F/T search lines across the footprint (centre line first), probes
  converging on the object from seven directions, and a rectangle or circle fitted to them.
# Each phase is a node: the viewer shows which one runs, and a round can be dropped or
# reordered here. A loop over the queued lines ends when ProbeLine finds none left.
params:
  scan_speed:
    type: float
    default: 0.08
    doc: guarded F/T scan speed (m/s)
  slow_noise:
    type: float
    default: 1.5
    doc: above this F/T noise measured at rest (N) the scans slow in proportion (0 never)
  max_rest_samples:
    type: int
    default: 120
    doc: above slow_noise the probes read the F/T at rest longer, up to this many ticks, so the tare stays as good as at slow_noise (12 never)
  scan_tare_lag:
    type: int
    default: 50
    doc: the scans' readings join the rest readings in their tare once they are this many ticks old (0 the rest readings alone)
  probe_height:
    type: float
    default: 0.05
    doc: probe height above the table (m); low, so that a touch cannot tip the object
  grasp_height:
    type: float
    default: 0.065
    doc: grasp height above the table (m)
root:
  sequence:
    name: LocalizePlus
    memory: true
    children:
      - behaviour: MoveHome
        name: ToolDown
      - behaviour: PlanSearchLines
        name: PlanSearch
        params: {probe_height: "${probe_height}"}
        inputs: {footprint: footprint, min_z: min_z}
        outputs: {probe: probe, plus_memory: /plus_memory}
      - failure_is_success:
          name: Search
          child:
            repeat:
              name: EachSearchLine
              num_success: -1
              child:
                behaviour: ProbeLine
                name: SearchLine
                params: {scan_speed: "${scan_speed}", slow_noise: "${slow_noise}", max_rest_samples: "${max_rest_samples}", scan_tare_lag: "${scan_tare_lag}", stop_on_contact: true}
                outputs: {probe: probe, plus_memory: /plus_memory}
      - behaviour: PlanProbeRound
        name: PlanRound1
        params: {round: 1}
        outputs: {probe: probe}
      - failure_is_success:
          name: Round1
          child:
            repeat:
              name: EachRound1Line
              num_success: -1
              child:
                behaviour: ProbeLine
                name: Round1Line
                params: {scan_speed: "${scan_speed}", slow_noise: "${slow_noise}", max_rest_samples: "${max_rest_samples}", scan_tare_lag: "${scan_tare_lag}"}
                outputs: {probe: probe, plus_memory: /plus_memory}
      - behaviour: PlanProbeRound
        name: PlanRound2
        params: {round: 2}
        outputs: {probe: probe}
      - failure_is_success:
          name: Round2
          child:
            repeat:
              name: EachRound2Line
              num_success: -1
              child:
                behaviour: ProbeLine
                name: Round2Line
                params: {scan_speed: "${scan_speed}", slow_noise: "${slow_noise}", max_rest_samples: "${max_rest_samples}", scan_tare_lag: "${scan_tare_lag}"}
                outputs: {probe: probe, plus_memory: /plus_memory}
      - behaviour: PlanProbeRound
        name: PlanRound3
        params: {round: 3}
        outputs: {probe: probe}
      - failure_is_success:
          name: Round3
          child:
            repeat:
              name: EachRound3Line
              num_success: -1
              child:
                behaviour: ProbeLine
                name: Round3Line
                params: {scan_speed: "${scan_speed}", slow_noise: "${slow_noise}", max_rest_samples: "${max_rest_samples}", scan_tare_lag: "${scan_tare_lag}"}
                outputs: {probe: probe, plus_memory: /plus_memory}
      - behaviour: LeaveProbedObject
        name: LeaveObject
        params: {scan_speed: "${scan_speed}"}
        inputs: {probe: probe}
      - behaviour: FitOutline
        name: FitOutline
        params: {grasp_height: "${grasp_height}"}
        inputs: {probe: probe}
        outputs: {shape: shape, center: center, grasp_z: grasp_z, approach: approach}
