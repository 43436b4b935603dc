# The steps of TryGraspLattice (paper, "Grasping"): a tree that writes
# `behaviour: TryGraspLattice` runs this file in its place, with the params and
# port keys it gave (behaviours/grasp.py declares them; the defaults live there).
#
#   in:  center (Point2), approach (Vector2), grasp_z (float)
#   out: grasp_pose (Pose), grasp_attempts (int)
#
# The lattice is planned once; then each pose is tried in turn until a grasp holds:
# to the pre-grasp, open, approach, close, check, lift, check. A failed attempt opens
# and backs out; a pose refused on the way (a wrist singularity, say) is skipped
# without counting. NextPose ends the loop when the object is held or the lattice is
# spent, and Result gives the outcome. Copy this file and name the copy in a
# `subtree:` node to change a retry or a fallback.
tree: try_grasp_lattice
description: Initial grasp along v2, then the lattice of alternatives until a grasp holds.
steps_of: TryGraspLattice
root:
  sequence:
    name: TryGraspLattice
    memory: true
    children:
      - behaviour: PlanGraspLattice
        name: PlanLattice
        params:
          behind_min: "${behind_min}"
          behind_max: "${behind_max}"
          behind_steps: "${behind_steps}"
          side_min: "${side_min}"
          side_max: "${side_max}"
          side_steps: "${side_steps}"
          yaw_min_deg: "${yaw_min_deg}"
          yaw_max_deg: "${yaw_max_deg}"
          yaw_steps: "${yaw_steps}"
        inputs: {center: center, approach: approach, grasp_z: grasp_z}
        outputs: {lattice: lattice}
      - failure_is_success:
          name: UntilHeld
          child:
            repeat:
              name: EachPose
              num_success: -1
              within_tick: true
              child:
                sequence:
                  name: Attempt
                  memory: true
                  children:
                    - behaviour: NextLatticePose
                      name: NextPose
                      params:
                        max_attempts: "${max_attempts}"
                        tcp_depth: "${tcp_depth}"
                        approach_distance: "${approach_distance}"
                        min_wrist_deg: "${min_wrist_deg}"
                      outputs: {lattice: lattice}
                    - selector:
                        name: ReachOrSkip
                        memory: true
                        children:
                          - sequence:
                              name: Reach
                              memory: true
                              children:
                                - behaviour: ToPreGrasp
                                  name: ToPreGrasp
                                  params:
                                    speed: "${transit_speed}"
                                    accel: "${accel}"
                                    clearance: "${clearance}"
                                  outputs: {lattice: lattice}
                                - selector:
                                    name: GraspOrBackOut
                                    memory: true
                                    children:
                                      - sequence:
                                          name: Grasp
                                          memory: true
                                          children:
                                            - behaviour: LatticeJaws
                                              name: Open
                                              params: {close: false, force: "${force}"}
                                              inputs: {lattice: lattice}
                                            - behaviour: ApproachGrasp
                                              name: Approach
                                              params: {speed: "${approach_speed}", accel: "${accel}"}
                                              inputs: {lattice: lattice}
                                            - behaviour: LatticeJaws
                                              name: Close
                                              params: {close: true, force: "${force}"}
                                              inputs: {lattice: lattice}
                                            - behaviour: CheckGraspClosed
                                              name: CheckClosed
                                              params: {min_width: "${min_width}"}
                                            - behaviour: LiftGrasp
                                              name: Lift
                                              params:
                                                speed: "${transit_speed}"
                                                accel: "${accel}"
                                                lift: "${lift}"
                                              inputs: {lattice: lattice}
                                            - behaviour: CheckGraspLifted
                                              name: CheckLifted
                                              params: {min_width: "${min_width}"}
                                            - behaviour: BookGrasp
                                              name: Held
                                              outputs: {lattice: lattice}
                                      - behaviour: BackOutGrasp
                                        name: BackOut
                                        params:
                                          speed: "${transit_speed}"
                                          accel: "${accel}"
                                          distance: "${approach_distance}"
                                          force: "${force}"
                                        inputs: {lattice: lattice}
                          - behaviour: SkipLatticePose
                            name: SkipPose
                            outputs: {lattice: lattice}
      - behaviour: GraspLatticeResult
        name: Result
        inputs: {lattice: lattice}
        outputs: {grasp_pose: grasp_pose, grasp_attempts: grasp_attempts}
