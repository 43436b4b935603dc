# Example: one descent at a chosen pan of the stretched arm, then the precise-localization subtree;
# the centre estimate ends on the blackboard (/center, /grasp_z) and in an info
# event; nothing is grasped. Shows how to include a subtree and remap its keys.
#
#   bt-blind run examples/localize_only --set pan_deg=0
tree: localize_only
description: Descend once at x, localize the touched object with F/T scans, report the centre.
goal: any_localized  # an inventory: success is having found an object
params:
  pan_deg:
    type: float
    default: 0.0
    doc: pan of the stretched arm for the single descent (deg, negative = right)
root:
  sequence:
    name: localize_only
    memory: true
    children:
      - behaviour: SweepStep
        name: AboveTable
        params: {pan_min_deg: "${pan_deg}", pan_max_deg: "${pan_deg}", step_deg: 1.0}
      - behaviour: DescendUntilSkinContact
        name: Descend
      - behaviour: Retreat
        name: RaiseArm
      - subtree:
          file: ../localize.yaml
          name: Localize
          remap:
            footprint: footprint
            min_z: min_z
            center: found_center
            grasp_z: grasp_z
            approach: approach
      - behaviour: Retreat
        name: ReturnUp
