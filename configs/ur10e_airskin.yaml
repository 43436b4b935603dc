# The paper's setup: UR10e + OnRobot RG6 + AIRSKIN (10 pads), robot base at the origin,
# the table along +y. Every key is documented in docs/real-robot.md.
#
#   bt-blind check-rig configs/ur10e_airskin.yaml                        # live readings, no motion
#   bt-blind run clear_table --rig real --config configs/ur10e_airskin.yaml --dry-run
#   bt-blind run clear_table --rig real --config configs/ur10e_airskin.yaml
#
# Addresses are placeholders for a typical lab network: change them to yours.
# The pad offsets mirror the simulated skin (hardware/sim/skin.py); measure them on your robot.

name: ur10e_airskin

robot:
  ip: 192.168.1.10              # UR controller (RTDE port 30004)
  rtde_frequency: 500           # Hz; e-series runs RTDE at 500 Hz
  connect_timeout: 3.0          # s, for the RTDE handshake
  tcp_offset: [0.0, 0.0, 0.215, 0.0, 0.0, 0.0]  # flange -> fingertip centre (UR pose, m / rad)
  payload: 1.25                 # kg: RG6 with quick changer
  watchdog_hz: 4                # robot-side RTDE watchdog: the controller stops the program if not kicked
  #                             # this often (250 ms: above the longest control cycle of a clear_table
  #                             # run through the emulator, 0.18 s, and below the host watchdog's 0.5 s)
  state_timeout: 0.1            # s without a new RTDE state (500 Hz) before the arm is stopped

gripper:
  ip: 192.168.1.1               # OnRobot Compute Box
  port: 502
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
  host: 0.0.0.0                 # listen on every interface for the skin controller's datagrams
  port: 50100
  # sender: 192.168.1.20        # the skin controller's address: set it, and datagrams from
  #                             # any other host are dropped (unset: any sender is taken)
  rate_hz: 30                   # the controller's sample rate
  stale_timeout: 0.5            # s without a datagram before the arm is stopped
  detector: {k: 4.0, threshold: 0.5, window: 30}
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
