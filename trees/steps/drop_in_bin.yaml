# The steps of DropInBin (paper, "Grasping": the object is moved to the bin): a tree that
# writes `behaviour: DropInBin` runs this file in its place, with the params and port
# keys it gave (behaviours/drop_in_bin.py declares them; the defaults live there).
#
#   in:  grasp_depth (float, optional)
#   out: basket (Basket, global /basket: what the run has binned so far)
#
# Plan the carry and rise with the object. A lateral grasp is carried upright: the arm
# swings about its base, then each drop spot is tried in turn (NextSpot picks it; a
# lowering that stops high on an object binned before marks the place taken and the next
# spot comes, three at most; a refused turn over the basket is tried without turning).
# Where the swing or a line over the basket is refused, or for a grasp from above, the
# tool-down carry. Then let go, and check that the gripper holds nothing.
tree: drop_in_bin
description: Carry the grasped object to the basket, release it, confirm it left the gripper.
steps_of: DropInBin
root:
  sequence:
    name: DropInBin
    memory: true
    children:
      - behaviour: PlanCarry
        name: PlanCarry
        params:
          lift: "${lift}"
          carry_z: "${carry_z}"
          drop_z: "${drop_z}"
          min_width: "${min_width}"
          lost_ticks: "${lost_ticks}"
          lost_closing: "${lost_closing}"
          carry: "${carry}"
          object_radius: "${object_radius}"
          release_gap: "${release_gap}"
        inputs: {grasp_depth: grasp_depth}
        outputs: {carry: carry, basket: basket}
      - behaviour: RiseWithObject
        name: Rise
        params: {speed: "${speed}", accel: "${accel}"}
        inputs: {carry: carry}
      - selector:
          name: CarryToBasket
          memory: true
          children:
            - sequence:
                name: Upright
                memory: true
                children:
                  - behaviour: CarryUpright
                    name: IfUpright
                    inputs: {carry: carry}
                  - behaviour: SwingToBasket
                    name: Swing
                    params: {joint_speed: "${joint_speed}", joint_accel: "${joint_accel}"}
                    outputs: {carry: carry}
                  - failure_is_success:
                      name: UntilPlaced
                      child:
                        repeat:
                          name: EachSpot
                          num_success: -1
                          within_tick: true
                          child:
                            sequence:
                              name: Spot
                              memory: true
                              children:
                                - behaviour: NextDropSpot
                                  name: NextSpot
                                  params:
                                    hold_depth: "${hold_depth}"
                                    place_z: "${place_z}"
                                    wall_margin: "${wall_margin}"
                                    max_turn_deg: "${max_turn_deg}"
                                    turn_step_deg: "${turn_step_deg}"
                                  inputs: {basket: basket}
                                  outputs: {carry: carry}
                                - failure_is_success:
                                    name: HowEverItEnds
                                    child:
                                      sequence:
                                        name: PlaceThere
                                        memory: true
                                        children:
                                          - behaviour: MoveOverSpot
                                            name: OverSpot
                                            params:
                                              speed: "${speed}"
                                              accel: "${accel}"
                                              hold_depth: "${hold_depth}"
                                              turn_speed: "${turn_speed}"
                                            outputs: {carry: carry}
                                          - behaviour: ZeroOverSpot
                                            name: AtRest
                                            params: {rest_samples: "${rest_samples}"}
                                            outputs: {carry: carry}
                                          - behaviour: LowerIntoBasket
                                            name: Lower
                                            params:
                                              place_speed: "${place_speed}"
                                              accel: "${accel}"
                                              place_force: "${place_force}"
                                              guard_sigmas: "${guard_sigmas}"
                                              stack_tolerance: "${stack_tolerance}"
                                            outputs: {carry: carry}
                  - behaviour: DropPlaced
                    name: Placed
                    inputs: {carry: carry}
            - sequence:
                name: ToolDown
                memory: true
                children:
                  - behaviour: StillHolding
                    name: StillHolding
                    inputs: {carry: carry}
                  - behaviour: CarryToolDown
                    name: CarryToolDown
                    params: {speed: "${speed}", accel: "${accel}"}
                    inputs: {carry: carry}
      - behaviour: ReleaseInBasket
        name: Release
        params:
          speed: "${speed}"
          accel: "${accel}"
          force: "${force}"
          settle: "${settle}"
          backoff: "${backoff}"
        inputs: {carry: carry}
      - behaviour: CheckReleased
        name: CheckReleased
        inputs: {carry: carry}
        outputs: {basket: basket}
