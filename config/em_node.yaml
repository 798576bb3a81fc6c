# em_node parameters (ROS 2 parameter file), generated from the node's
# parameter table by `python -m hev_em_sim.node_files`: do not edit by hand.
#   em_node --ros-args --params-file config/em_node.yaml
# Every value is checked at start; a bad one stops the node with a one-line error (exit code 2).
em_node:
  ros__parameters:
    vehicle: ""                   # vehicle YAML file; '' = the bundled config/p_hev_midsize.yaml
    strategy: "ecms-pi"           # the energy-management law; baseline | ecms | ecms-pi | ecms-api
    # lambda_gpj:                 # constant lambda of 'ecms' [g/J]; 0..0.001
    #   unset: the vehicle's strategy.lambda0_gpj; set it to override the vehicle
    modes: "all"                  # modes the law may use: all | none | a list such as 'MA,C'
    # k_p_gpj:                    # PI gain K_P of ecms-pi [g/J per unit SOE error]; 0..0.01; settable at run time
    #   unset: the vehicle's strategy.k_p_gpj; set it to override the vehicle
    # k_i_gpjs:                   # PI gain K_I of ecms-pi [g/J per unit SOE error and s]; 0..0.0001; settable at run time
    #   unset: the vehicle's strategy.k_i_gpjs; set it to override the vehicle
    stale_timeout_s: 2.0          # while active: STALE (log and /diagnostics) if no demand arrives for this long once demands came [s]; 0.01..3600
    diagnostics_period_s: 1.0     # period of /diagnostics [s]; 0.01..60
    autostart: true               # configure and activate at start; false: stay unconfigured for a lifecycle manager (hev-em lifecycle, bringup)
