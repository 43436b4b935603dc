# The paper's whole pipeline ("No Need to Look!", Fig. 2): rough scan with the
# whole-body skin, precise F/T localization, lateral grasp, basket.
#
#   bt-blind run clear_table            # default scene: the can at (0, 0.6)
#
# The sweep steps right to left; at each step the arm descends until a pad
# touches or the safety height is reached. On a contact the localization and
# grasp-and-bin subtrees run; then (or after no contact) the arm returns to the
# raised pose and the sweep resumes where it stopped, so several objects are
# cleared in one run. The run ends at the leftmost position: SUCCESS.
tree: clear_table
description: Sweep the table with the skin, localize each touched object by F/T, grasp it and bin it.
goal: all_localized_binned  # every object it localized must end in the basket
params:
  sweep_step_deg:
    type: any
    default: null
    doc: pan step of the stretched arm (deg, a number); null derives it from the pad footprints
  sweep_tilt_deg:
    type: float
    default: 28.6
    doc: raised posture, upper arm above horizontal (deg)
  descent_speed:
    type: float
    default: 0.15
    doc: descent speed of the arm's far end (m/s)
  footprint_margin:
    type: float
    default: 0.05
    doc: inflation of the contacting pad's footprint (m)
  scan_speed:
    type: float
    default: 0.08
    doc: F/T scan speed of the precise localization (m/s)
  landing_threshold:
    type: float
    default: 6.0
    doc: F/T force (N) that stops the localization's descents to the probe height (landed on something)
root:
  sequence:
    name: clear_table
    memory: true
    children:
      - behaviour: OpenGripper
      - selector:
          name: Sweep
          memory: true
          children:
            - repeat:
                name: EachStep
                num_success: -1
                child:
                  sequence:
                    name: Step
                    memory: true
                    children:
                      - behaviour: SweepStep
                        name: SweepStep
                        params:
                          step_deg: "${sweep_step_deg}"
                          tilt_deg: "${sweep_tilt_deg}"
                      - failure_is_success:
                          name: IfContact
                          child:
                            sequence:
                              name: HandleContact
                              memory: true
                              children:
                                - behaviour: DescendUntilSkinContact
                                  name: Descend
                                  params:
                                    speed: "${descent_speed}"
                                    margin: "${footprint_margin}"
                                - behaviour: Retreat
                                  name: RaiseArm
                                - subtree:
                                    file: localize.yaml
                                    name: Localize
                                    params: {scan_speed: "${scan_speed}", landing_threshold: "${landing_threshold}"}
                                    remap:
                                      footprint: footprint
                                      min_z: min_z
                                      center: center
                                      grasp_z: grasp_z
                                      approach: approach
                                - subtree:
                                    file: grasp_and_bin.yaml
                                    name: GraspAndBin
                                    remap:
                                      center: center
                                      approach: approach
                                      grasp_z: grasp_z
                      - behaviour: Retreat
                        name: ReturnUp
            - behaviour: SweepDone
