# plant_sim_node parameters (ROS 2 parameter file), generated from the node's
# parameter table by `python -m hev_em_sim.node_files`: do not edit by hand.
#   plant_sim_node --ros-args --params-file config/plant_sim_node.yaml
# Every value is checked at start; a bad one stops the node with a one-line error (exit code 2).
plant_sim_node:
  ros__parameters:
    vehicle: ""                   # vehicle YAML file; '' = the bundled config/p_hev_midsize.yaml
    cycle: "nedc"                 # bundled name (nedc, wltc3b, udds, ftp75, hwfet, us06), cycle CSV or cycle bag
    mode: "lockstep"              # timing of the steps; lockstep | realtime
    command_timeout_s: 1.0        # lockstep: wall time to wait for a step's command before the fallback [s]; 0.0001..3600
    rate_factor: 1.0              # realtime: simulated seconds per wall second [-]; 0.01..1000
    start_timeout_s: 10.0         # longest wait for em_node (and other readers) before step 0 [s]; 0..3600
    start_delay_s: 0.0            # extra wait once the peers matched [s]; 0..3600
    min_subscribers: 1            # readers of hev/drive_demand to wait for before step 0 (2 with a recorder); 0..100
    # soe0:                       # initial state of energy [-]; 0..1
    #   unset: the vehicle's battery.soe0; set it to override the vehicle
    soe_bias: 0.0                 # bias of the SOE em_node is told [-]; -0.2..0.2
    soe_noise_sigma: 0.0          # standard deviation of the SOE noise em_node is told [-] (seeded per step); 0..0.1
    soe_noise_seed: 0             # seed of the SOE noise; 0..4.61169e+18
    exit_at_end: true             # exit when the cycle ends (false: stay alive, e.g. for inspection)
    diagnostics_period_s: 1.0     # period of /diagnostics [s]; 0.01..60
