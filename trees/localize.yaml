# Precise localization (paper, "Object Localization", Alg. 1), as a reusable subtree.
#
# Interface (keys as written here; the including file remaps them):
#   in:  footprint (Footprint: the area to scan), min_z (float: the pad's lowest height)
#   out: center (Point2), grasp_z (float), approach (Vector2: v2, the grasp's approach)
# Included by clear_table.yaml (area = the contacting pad's footprint) and by
# baseline_ee_only.yaml (area = the whole table).
tree: localize
description: >
  Move to the tool-down home posture, then Alg. 1: F/T scan lines inside the area from its
  rear-left corner towards the base; on a contact the orthogonal probe; if that
  misses, p1 is discarded and the next line is scanned. Ends with the centre estimate.
params:
  scan_speed:
    type: float
    default: 0.08
    doc: F/T scan speed (m/s); slow enough that the contact stops the arm before the object moves
  force_threshold:
    type: float
    default: 6.0
    doc: lateral F/T force (N) that counts as contact (5 standard deviations of the UR10e's force noise, docs/sim.md)
  landing_threshold:
    type: float
    default: 6.0
    doc: F/T force (N) that stops a descent to the probe height (it landed on something)
  probe_drop:
    type: float
    default: 0.02
    doc: probe this far below the pad's lowest point (m)
  max_probes:
    type: int
    default: 8
    doc: how many first contacts may be discarded (orthogonal misses) before giving up
root:
  sequence:
    name: Localize
    memory: true
    children:
      - behaviour: MoveHome
        name: ToolDown
      - retry:
          name: UntilBothContacts
          num_failures: "${max_probes}"
          child:
            sequence:
              name: ScanAndProbe
              memory: true
              children:
                - behaviour: LinearScanFT
                  name: ScanLines
                  params:
                    scan_speed: "${scan_speed}"
                    force_threshold: "${force_threshold}"
                    landing_threshold: "${landing_threshold}"
                    probe_drop: "${probe_drop}"
                  inputs: {footprint: footprint}
                  outputs: {p1: p1, v1: v1, probe_z: probe_z, scan_state: scan_state}
                - behaviour: OrthogonalProbe
                  name: ProbeOrthogonal
                  params:
                    scan_speed: "${scan_speed}"
                    force_threshold: "${force_threshold}"
                    landing_threshold: "${landing_threshold}"
                    probe_drop: "${probe_drop}"
                  inputs: {footprint: footprint, p1: p1, v1: v1, probe_z: probe_z}
                  outputs: {p2: p2, v2: v2}
      - behaviour: EstimateCenter
        name: EstimateCenter
        inputs: {p1: p1, v1: v1, p2: p2, v2: v2, min_z: min_z}
        outputs: {center: center, grasp_z: grasp_z, approach: approach}
