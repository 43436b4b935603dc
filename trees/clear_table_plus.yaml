# Beyond the paper (docs/plus.md): the paper's skin sweep, with shape-aware localization,
# ranked grasps, resumed descents and a memory of what the robot has found.
#
#   bt-blind run clear_table_plus            # default scene: the can at (0, 0.6)
#   bt-blind experiment shapes --tree clear_table_plus
#
# At each sweep position the arm descends until a pad touches (the paper's rough scan).
# A contact is localized by F/T probes from several sides and a fitted rectangle or circle
# (localize_plus.yaml), grasped along the fitted shape's axes, best fit first, with the jaw
# width checked before lifting, and binned. Then the descent at the same position is resumed,
# so a second object under the same strip is found before the sweep steps on. A place where
# two attempts failed is not searched again. The run ends at the leftmost position: SUCCESS.
tree: clear_table_plus
description: Skin sweep with resumed descents, shape-fitting F/T localization, ranked grasps, bin.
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
    doc: descent speed of the arm's far end near the objects (m/s)
  descent_fast_speed:
    type: float
    default: 0.9
    doc: descent speed (m/s) while every pad over the table is above the tallest object's height
  slow_height:
    type: float
    default: 0.40
    doc: slow down once a pad over the table is this high (m); the fast phase brakes within ~8 cm
  descent_accel:
    type: float
    default: 2.0
    doc: descent acceleration of the arm's far end (m/s^2)
  footprint_margin:
    type: float
    default: 0.05
    doc: inflation of the contacting pad's footprint (m)
  scan_speed:
    type: float
    default: 0.08
    doc: F/T scan speed of the probes (m/s)
  slow_noise:
    type: float
    default: 1.5
    doc: above this F/T noise measured at rest (N) the probes scan slower in proportion (0 never)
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
    doc: F/T probe height above the table (m)
  grasp_height:
    type: float
    default: 0.09
    doc: lateral grasp height above the table (m)
  return_speed:
    type: float
    default: 2.0
    doc: joint speed (rad/s) of the rise after an empty descent (upwards, nothing to hit)
  return_accel:
    type: float
    default: 4.0
    doc: joint acceleration (rad/s^2) of that rise
  max_failures:
    type: int
    default: 2
    doc: a place where this many attempts failed is skipped by later descents
  carry_z:
    type: float
    default: 0.40
    doc: carry height of the TCP (m); the object hangs ~9 cm below it, above a 27 cm neighbour
  carry_joint_speed:
    type: float
    default: 1.0
    doc: base speed of the upright swing to the basket (rad/s)
  carry_joint_accel:
    type: float
    default: 1.5
    doc: base acceleration of that swing (rad/s^2)
  carry_accel:
    type: float
    default: 1.0
    doc: Cartesian acceleration of the carry's lines (m/s^2)
  max_attempts:
    type: int
    default: 6
    doc: ranked grasp attempts per object
  release_gap:
    type: float
    default: 0.04
    doc: at the release in the basket, open this much (m) wider than the held object, not fully, so the fingers need less room among the objects binned before
  basket_max_turn_deg:
    type: float
    default: 90.0
    doc: over the basket the tool may turn about the vertical by up to this much (deg) when the grasp's own approach leaves no drop spot clear of the objects binned before
  return_lift:
    type: float
    default: 0.30
    doc: after handling a contact, rise this much (m) before the joint move back to the sweep posture
root:
  sequence:
    name: clear_table_plus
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
                          name: UntilNoContact
                          child:
                            repeat:
                              name: EachObjectHere
                              num_success: -1
                              child:
                                sequence:
                                  name: HandleContact
                                  memory: true
                                  children:
                                    - behaviour: DescendRecorded
                                      name: Descend
                                      params:
                                        speed: "${descent_speed}"
                                        fast_speed: "${descent_fast_speed}"
                                        accel: "${descent_accel}"
                                        slow_height: "${slow_height}"
                                        margin: "${footprint_margin}"
                                        max_failures: "${max_failures}"
                                      outputs: {plus_memory: /plus_memory}
                                    - behaviour: Retreat
                                      name: RaiseArm
                                    - selector:
                                        name: ClearOrBook
                                        memory: true
                                        children:
                                          - sequence:
                                              name: Clear
                                              memory: true
                                              children:
                                                - subtree:
                                                    file: localize_plus.yaml
                                                    name: Localize
                                                    params:
                                                      scan_speed: "${scan_speed}"
                                                      slow_noise: "${slow_noise}"
                                                      max_rest_samples: "${max_rest_samples}"
                                                      scan_tare_lag: "${scan_tare_lag}"
                                                      probe_height: "${probe_height}"
                                                      grasp_height: "${grasp_height}"
                                                    remap:
                                                      footprint: footprint
                                                      min_z: min_z
                                                      shape: shape
                                                      center: center
                                                      grasp_z: grasp_z
                                                - subtree:
                                                    file: grasp_plus.yaml
                                                    name: Grasp
                                                    params: {max_attempts: "${max_attempts}"}
                                                    remap:
                                                      shape: shape
                                                      grasp_z: grasp_z
                                                      grasp_pose: grasp_pose
                                                      grasp_attempts: grasp_attempts
                                                      grasp_width: grasp_width
                                                      grasp_depth: grasp_depth
                                                - behaviour: DropInBin
                                                  name: DropInBin
                                                  params:
                                                    carry_z: "${carry_z}"
                                                    joint_speed: "${carry_joint_speed}"
                                                    joint_accel: "${carry_joint_accel}"
                                                    accel: "${carry_accel}"
                                                    release_gap: "${release_gap}"
                                                    max_turn_deg: "${basket_max_turn_deg}"
                                                    lost_closing: 0.005
                                                - behaviour: RecordOutcome
                                                  name: BookBinned
                                                  params: {outcome: binned}
                                                  outputs: {plus_memory: /plus_memory}
                                          - sequence:
                                              name: SetDownAndBook
                                              memory: true
                                              children:
                                                - failure_is_success:
                                                    name: SetDownIfHeld
                                                    child:
                                                      behaviour: SetDownHeld
                                                      name: SetDownHeld
                                                - behaviour: RecordOutcome
                                                  name: BookFailed
                                                  params: {outcome: failed}
                                                  outputs: {plus_memory: /plus_memory}
                                    - behaviour: Retreat
                                      name: ReturnUp
                                      params: {lift: "${return_lift}"}
                      - behaviour: Retreat
                        name: StepUp
                        params: {speed: "${return_speed}", accel: "${return_accel}", lift: 0.0}
            - behaviour: SweepDone
