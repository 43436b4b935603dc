# Ranked grasps on a fitted outline ("beyond the paper", docs/plus.md), as a reusable subtree.
#
# Interface (keys as written here; the including file remaps them):
#   in:  shape (FittedOutline), grasp_z (float)
#   out: grasp_pose (Pose), grasp_attempts (int), grasp_width (float), grasp_depth (float)
#   memory: /plus_memory (global: the free space ranks the approaches)
#
# The candidates are ranked once; then each is tried in turn until the object is held:
# move over it, close on the object, check the jaw width, lift, check the grasp. A failed
# attempt backs out and the next candidate comes (NextGrasp ends the loop when the object
# is held or no candidate is left). GraspResult gives the outcome.
tree: grasp_plus
description: >
  Grasp candidates along the fitted outline's axes, best fit first, each checked by the
  closed jaw width before lifting and by the gripper's grasp detection after.
params:
  max_attempts:
    type: int
    default: 6
    doc: close the jaws at most this many times
root:
  sequence:
    name: GraspPlus
    memory: true
    children:
      - behaviour: RankGrasps
        name: Rank
        inputs: {shape: shape, grasp_z: grasp_z}
        outputs: {grasp: grasp, plus_memory: /plus_memory}
      - failure_is_success:
          name: UntilHeld
          child:
            repeat:
              name: EachCandidate
              num_success: -1
              child:
                sequence:
                  name: Attempt
                  memory: true
                  children:
                    - behaviour: NextGrasp
                      name: NextCandidate
                      params: {max_attempts: "${max_attempts}"}
                      outputs: {grasp: grasp}
                    - selector:
                        name: TryOrBackOut
                        memory: true
                        children:
                          - sequence:
                              name: Try
                              memory: true
                              children:
                                - behaviour: MoveOverGrasp
                                  name: MoveOver
                                  outputs: {grasp: grasp, plus_memory: /plus_memory}
                                - behaviour: CloseOnObject
                                  name: Close
                                  outputs: {grasp: grasp}
                                - behaviour: CheckJawWidth
                                  name: CheckWidth
                                  outputs: {grasp: grasp, plus_memory: /plus_memory}
                                - behaviour: LiftObject
                                  name: Lift
                                  outputs: {grasp: grasp}
                                - behaviour: CheckHeld
                                  name: CheckHeld
                                  outputs: {grasp: grasp}
                          - behaviour: BackOut
                            name: BackOut
                            outputs: {grasp: grasp}
      - behaviour: GraspResult
        name: Result
        inputs: {grasp: grasp}
        outputs:
          grasp_pose: grasp_pose
          grasp_attempts: grasp_attempts
          grasp_width: grasp_width
          grasp_depth: grasp_depth
