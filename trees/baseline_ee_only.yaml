# The paper's baseline ("Baseline Method"): no skin; the precise localization's
# F/T scan lines cover the whole table with the end-effector only. Every object
# met is localized, grasped and binned; the scan then continues with the next
# line. Much slower than clear_table (paper: 1135 s vs 87 s on an empty table).
#
#   bt-blind run baseline_ee_only
tree: baseline_ee_only
description: End-effector-only baseline - scan the whole table with F/T lines, grasp and bin each object met.
goal: all_localized_binned  # every object it localized must end in the basket
params:
  probe_ref_z:
    type: float
    default: 0.12
    doc: reference height (m) in place of a pad's lowest point; the probe scans probe_drop below it
  scan_speed:
    type: float
    default: 0.08
    doc: F/T scan speed (m/s)
  force_threshold:
    type: float
    default: 9.0
    doc: >-
      lateral F/T force (N) that counts as contact. Higher than clear_table's 6 N, as
      the paper lowered the sensor's sensitivity for the baseline's long moves: a whole
      empty table scanned at 6 N gives 2-3 false contacts a run; the largest lateral
      reading of three empty-table scans was 6.7-7.0 N (docs/results.md), and 6.1-7.0 N
      since the guards read every sample as a 20 ms mean (seeds 1-3, CHANGELOG)
  landing_threshold:
    type: float
    default: 9.0
    doc: >-
      F/T force (N) that stops a descent to the probe height, lowered alike: at 6 N
      noise alone stopped the orthogonal probes' descents in free air
root:
  sequence:
    name: baseline_ee_only
    memory: true
    children:
      - behaviour: OpenGripper
      - behaviour: WorkspaceArea
        name: WholeTable
        params: {min_z: "${probe_ref_z}"}
        outputs: {footprint: footprint, min_z: min_z}
      - selector:
          name: ScanTable
          memory: true
          children:
            - repeat:
                name: EachObject
                num_success: -1
                child:
                  sequence:
                    name: FindAndClear
                    memory: true
                    children:
                      - subtree:
                          file: localize.yaml
                          name: Localize
                          params: {scan_speed: "${scan_speed}", force_threshold: "${force_threshold}", landing_threshold: "${landing_threshold}", max_probes: 20}
                          remap:
                            footprint: footprint
                            min_z: min_z
                            center: center
                            grasp_z: grasp_z
                            approach: approach
                            scan_state: scan_state
                      - failure_is_success:
                          name: TryToClear
                          child:
                            subtree:
                              file: grasp_and_bin.yaml
                              name: GraspAndBin
                              remap:
                                center: center
                                approach: approach
                                grasp_z: grasp_z
            - behaviour: ScanExhausted
              inputs: {scan_state: scan_state}
