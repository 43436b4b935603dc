# The steps of LinearScanFT (paper, "Object Localization", Alg. 1 lines 1-3 and 11): a
# tree that writes `behaviour: LinearScanFT` runs this file in its place, with the params
# and port keys it gave (behaviours/localize.py declares them; the defaults live there).
#
#   in:  footprint (Footprint)
#   out: p1 (Point2), v1 (Vector2), probe_z (float), scan_line, scan_state (ScanProgress)
#
# The lines are planned once per footprint (ticked again after an orthogonal miss, the
# scan resumes with the next line); then each line is scanned in turn until an F/T
# contact: over its start, zero, down to the probe height, scan. NextLine takes the same
# line further back after a descent that landed on something, else the next one, and
# ends the loop at a contact or after the last line; Result gives the outcome.
tree: linear_scan_ft
description: Alg. 1's scan lines inside the footprint until an F/T contact gives p1, v1.
steps_of: LinearScanFT
root:
  sequence:
    name: LinearScanFT
    memory: true
    children:
      - behaviour: PlanScanLines
        name: PlanLines
        params:
          spacing: "${spacing}"
          probe_drop: "${probe_drop}"
          min_clearance: "${min_clearance}"
          max_probe_height: "${max_probe_height}"
          transit_clearance: "${transit_clearance}"
          top_clearance: "${top_clearance}"
          start_margin: "${start_margin}"
          end_margin: "${end_margin}"
        inputs: {footprint: footprint}
        outputs: {scan_state: scan_state}
      - failure_is_success:
          name: UntilContact
          child:
            repeat:
              name: EachLine
              num_success: -1
              within_tick: true
              child:
                sequence:
                  name: Line
                  memory: true
                  children:
                    - behaviour: NextScanLine
                      name: NextLine
                      params:
                        landing_backoff: "${landing_backoff}"
                        max_backoffs: "${max_backoffs}"
                      outputs: {scan_state: scan_state}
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
                          outputs: {scan_state: scan_state}
      - behaviour: ScanResult
        name: Result
        inputs: {scan_state: scan_state}
        outputs: {p1: p1, v1: v1, probe_z: probe_z, scan_line: scan_line}
