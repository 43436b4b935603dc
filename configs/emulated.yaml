# The paper's rig emulated at the wire (bt-blind emulate): the same devices as
# configs/ur10e_airskin.yaml, on loopback addresses, over the simulation.
#
#   bt-blind emulate                                   # serves these addresses; fault commands on stdin
#   bt-blind check-rig configs/emulated.yaml           # in another terminal: live readings of all three
#
# docs/real-robot.md, "Rehearsing on the emulator", says what the emulator does and does not model.

name: emulated

robot:
  ip: 127.0.0.42                # the emulated UR controller (RTDE 30004, dashboard 29999)
  rtde_frequency: 500           # Hz; e-series runs RTDE at 500 Hz
  connect_timeout: 3.0          # s, for the RTDE handshake
  tcp_offset: [0.0, 0.0, 0.215, 0.0, 0.0, 0.0]  # flange -> fingertip centre (UR pose, m / rad)
  payload: 1.25                 # kg: RG6 with quick changer
  watchdog_hz: 2.5              # robot-side RTDE watchdog: the controller stops the program if not kicked
  #                             # this often (400 ms; 4 Hz on the robot). The emulator and the run
  #                             # share a 2-core host with the test suite: there cycles stalled past
  #                             # 250 ms and the controller stopped runs no test meant to stop
  state_timeout: 0.5            # s without a new RTDE state before the arm is stopped (0.1 on the
  #                             # robot; the emulator is not real-time on a busy host)

gripper:
  ip: 127.0.0.42                # the emulated Compute Box
  port: 5020                    # an unprivileged port (a Compute Box listens on 502)
  unit: 65                      # Modbus device address through the Quick Changer
  timeout: 1.0                  # s
  model: rg6
  max_width: 0.15               # m (the paper uses 15 cm of the RG6's 16)
  max_force: 120.0              # N
  effective_width: 0.06         # m: the gripper side that faces the object during scans
  empty_width: 0.012            # m: a grip narrower than this holds nothing
  use_fingertip_offset: true    # widths measured between the fingertips (registers 16 / 275)

skin:
  transport: udp
  host: 127.0.0.1               # where the emulated skin controller sends its datagrams
  port: 50100
  sender: 127.0.0.42            # the emulated skin controller: datagrams from any other host
  #                             # are dropped
  rate_hz: 30                   # the controller's sample rate
  stale_timeout: 0.5            # s without a datagram before the arm is stopped
  detector: {k: 5.0, threshold: 1.0, window: 30}   # the simulation's (its pads have 0.15 N of noise):
  #                             # k 4 and 0.5 would fire on noise about once every 8 s (10 pads at 30 Hz)
  pads:                         # in the order of the datagram's pressures
    - {name: upper_arm_shoulder, link: upper_arm, offset: [-0.085, -0.085, 0.176], rpy_deg: [90, 0, 0], size: [0.13, 0.15]}
    - {name: upper_arm_bottom, link: upper_arm, offset: [-0.365, -0.085, 0.176], rpy_deg: [90, 0, 0], size: [0.40, 0.15]}
    - {name: upper_arm_top, link: upper_arm, offset: [-0.365, 0.085, 0.176], rpy_deg: [-90, 0, 0], size: [0.40, 0.15]}
    - {name: upper_arm_elbow, link: upper_arm, offset: [-0.630, -0.085, 0.176], rpy_deg: [90, 0, 0], size: [0.12, 0.15]}
    - {name: forearm_elbow, link: forearm, offset: [0.005, -0.075, 0.039], rpy_deg: [90, 0, 0], size: [0.12, 0.12]}
    - {name: forearm_bottom, link: forearm, offset: [-0.220, -0.075, 0.039], rpy_deg: [90, 0, 0], size: [0.32, 0.12]}
    - {name: forearm_top, link: forearm, offset: [-0.220, 0.075, 0.039], rpy_deg: [-90, 0, 0], size: [0.32, 0.12]}
    - {name: forearm_wrist, link: forearm, offset: [-0.445, -0.075, 0.039], rpy_deg: [90, 0, 0], size: [0.12, 0.12]}
    - {name: wrist1, link: wrist1, offset: [0.0, 0.070, 0.110], rpy_deg: [0, -90, -90], size: [0.12, 0.12]}
    - {name: wrist2, link: wrist2, offset: [0.0, 0.0, 0.180], rpy_deg: [0, 0, 0], size: [0.12, 0.12]}

workspace:
  table_z: 0.0                  # table surface in the base frame (m)
  safety_height: 0.10           # the paper's safety height: the floor of the whole-body skin descent (m)
  scan_x: [-0.40, 0.40]         # the area the trees search (m)
  scan_y: [0.25, 0.95]
  basket: {xy: [0.69, 0.30], drop_z: 0.45, size: [0.30, 0.32]}
  home_q: [-1.5708, -1.9, 1.9, -1.571, -1.571, 0.0]   # rad: raised over the table, tool down

# The safety envelope (docs/real-robot.md, "The safety envelope"): every command, in the
# simulation too, is checked along its planned path against these; a command that breaks one
# is refused, never changed.
safety:
  box: {x: [-1.35, 1.35], y: [0.10, 1.60], z: [0.0, 1.20]}   # the cell the TCP stays in (m): the stretched sweep reaches 1.3 m
  arm_clearance: 0.02           # every link and skin pad stays this far above the table plane (m)
  tool_clearance: 0.01          # wrist 3, the gripper and the fingertips (m): probes and grasps go low
  base_radius: 0.12             # the tool keeps this far from the base's axis (m; the base housing is 9.5 cm)
  slow_zone_height: 0.15        # with the TCP below this height above the table ...
  slow_speed: 0.10              # ... it moves at most this fast (m/s): the scan speeds (reduced mode)
  max_linear_speed: 0.50        # m/s
  max_linear_accel: 1.5         # m/s^2
  max_joint_speed: 1.05         # rad/s
  max_joint_accel: 1.5          # rad/s^2
  force_limit: 100.0            # N at the wrist: above it the arm stops (UR's own recovery-mode force limit)
  stop_decel: 3.0               # m/s^2 of that stop

watchdog:
  timeout: 0.5                  # s: the longest the control loop may stall while the arm moves
