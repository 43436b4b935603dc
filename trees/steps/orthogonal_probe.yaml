# The steps of OrthogonalProbe (paper, "Object Localization", Alg. 1 lines 5-6): a tree
# that writes `behaviour: OrthogonalProbe` runs this file in its place, with the params
# and port keys it gave (behaviours/localize.py declares them; the defaults live there).
#
#   in:  footprint (Footprint), p1 (Point2), v1 (Vector2), probe_z (float)
#   out: p2 (Point2), v2 (Vector2)
#
# The orthogonal line beside p1 (on the previous, free scan line), a back off from the
# contact, then the one scan across v1; Result gives p2, v2, or fails (Alg. 1 then
# discards p1 and the line scan goes on).
tree: orthogonal_probe
description: Alg. 1's orthogonal scan towards p1, which gives p2 and v2.
steps_of: OrthogonalProbe
root:
  sequence:
    name: OrthogonalProbe
    memory: true
    children:
      - behaviour: PlanOrthogonalScan
        name: PlanLine
        params:
          spacing: "${spacing}"
          probe_drop: "${probe_drop}"
          min_clearance: "${min_clearance}"
          max_probe_height: "${max_probe_height}"
          transit_clearance: "${transit_clearance}"
          top_clearance: "${top_clearance}"
          depth: "${depth}"
          probe_half_depth: "${probe_half_depth}"
          side_clearance: "${side_clearance}"
        inputs: {footprint: footprint, p1: p1, v1: v1, probe_z: probe_z}
        outputs: {probe_state: probe_state}
      - behaviour: BackOffFromContact
        name: BackOff
        params: {backoff: "${backoff}", speed: "${scan_speed}", accel: "${scan_accel}"}
        inputs: {v1: v1}
      - failure_is_success:
          name: WithOrWithoutContact
          child:
            behaviour: ScanAlongLine
            name: ScanLine
            params:
              scan_speed: "${scan_speed}"
              scan_accel: "${scan_accel}"
              transit_speed: "${transit_speed}"
              transit_accel: "${transit_accel}"
              force_threshold: "${force_threshold}"
              landing_threshold: "${landing_threshold}"
              jaws_across: "${jaws_across}"
              settle: "${settle}"
              close_jaws: "${close_jaws}"
            outputs: {scan_state: probe_state}
      - behaviour: OrthogonalResult
        name: Result
        inputs: {probe_state: probe_state}
        outputs: {p2: p2, v2: v2}
