# The 2016 Toyota Prius Two of NREL FASTSim 3.1 (its vehicle file
# 2016_TOYOTA_Prius_Two.yaml, fastsim 3.1.0 from PyPI) as a power-split S/P-HEV,
# for a cross-check of our law against an independent simulator on the same car
# (bench/bench_fastsim_prius.py; docs/idealisations.md, "The Prius of FASTSim").
# [FS] = FASTSim's value; [2016] = a published figure of the car FASTSim does not
# give (its HEV has one engine and one motor on the transmission input, no
# planetary set); the rest is reasoned where it stands. SI units throughout.
name: prius_2016_fastsim
topology: series_parallel
p_aux_w: 1050.0           # [FS] pwr_aux_base_watts, fed by the battery (aux_cntrl AuxOnResPriority)

chassis:
  mass_kg: 1667.3         # [FS] 1635 kg test mass + 32.3 kg for the wheels' inertia (4 x 0.815 kg m^2 / r^2), which FASTSim books and our road load (10) has no term for
  cd_a_m2: 0.67932        # [FS] drag_coef 0.306 x frontal_area 2.22 m^2
  c_r: 0.0064             # [FS] wheel_rr_coef
  rho_air_kgpm3: 1.20     # [FS] air density of its runs (state.air_density)
  g_mps2: 9.81
  wheel_radius_m: 0.3175  # [FS] wheel_radius_meters
  r_b: 1.0                # FASTSim recovers all braking up to the machine's power (its friction-brake energy on UDDS is 0)

transmission:
  final_drive: 3.218      # [2016] ring gear to wheels (FASTSim has no ratios)
  gear_ratios: [1.0]      # no gearbox, eq. (11): omega_d = ring speed
  upshift_kmh: []
  efficiency: 0.98        # [FS] transmission eff_interp, both directions (docs/idealisations.md (I5))

engine:
  # The (33) form the schema needs; the S/P-HEV uses only h_f, the density and
  # idle_speed_radps (as the engine-on minimum speed). Printed by
  # tools/make_prius_fastsim.py: f_1 is the map's fuel at 0.5 % of P_max, alpha the
  # least-squares slope of the map over 1.5-80 % of P_max.
  h_f_jpg: 42600.0        # petrol lower heating value, as the other vehicle files
  fuel_density_gpl: 752.3 # FASTSim's litre: 33.7 kWh per US gallon = 32.05 MJ/L, / h_f
  idle_speed_radps: 104.7 # 1000 rpm: the least speed the engine runs at when on (FASTSim has no speeds)
  # Engine starts as FASTSim has them (docs/engine_starts.md): no fuel per start and no
  # minimum off-time, a 5 s minimum on-time (pt_cntrl fc_min_time_on_seconds).
  start_fuel_g: 0.0       # [FS] FASTSim charges no fuel per start
  min_on_s: 5.0           # [FS] fc_min_time_on_seconds
  min_off_s: 0.0          # [FS] no minimum off-time
  speed_radps:   [104.7, 157.1, 209.4, 261.8, 314.2, 366.5, 418.9, 471.2, 523.6, 544.5]
  f1_gps:        [0.0833, 0.0833, 0.0833, 0.0833, 0.0833, 0.0833, 0.0833, 0.0833, 0.0833, 0.0833]
  alpha1_hf:     [2.52, 2.66, 2.82, 2.91, 2.97, 3.02, 3.05, 3.05, 3.05, 3.05]
  alpha2_hf:     [2.52, 2.66, 2.82, 2.91, 2.97, 3.02, 3.05, 3.05, 3.05, 3.05]
  p_m2_fraction: [0.90, 0.90, 0.90, 0.90, 0.90, 0.90, 0.90, 0.90, 0.90, 0.90]
  torque_max_nm: [142.0, 142.0, 142.0, 142.0, 142.0, 142.0, 142.0, 142.0, 135.6, 130.4]

engine_map:
  # Construction (tools/make_prius_fastsim.py, docs/idealisations.md): FASTSim's
  # efficiency over output power [FS], eta = 0.08, 0.10, 0.26, 0.33, 0.355, 0.37, 0.38,
  # 0.38, 0.35, 0.34, 0.33, 0.32 at 0, 0.5, 1.5, 4, 6, 10, 14, 20, 40, 60, 80, 100 % of
  # 71 kW [FS], linear in between, no idle fuel [FS pwr_idle_fuel_watts 0]:
  #   fuel = P / (eta(P / 71 kW) h_f), P = tau omega, at every speed alike
  # Full load: 142 N m [2016, 2ZR-FXE], cut to 71 kW / omega above 4775 rpm.
  speed_radps: [104.7, 157.1, 209.4, 261.8, 314.2, 366.5, 418.9, 471.2, 523.6, 544.5]
  torque_nm: [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0, 80.0, 85.0, 90.0, 95.0, 100.0, 105.0, 110.0, 115.0, 120.0, 125.0, 130.0, 135.0, 140.0, 145.0]
  fuel_gps:
    - [0.0000, 0.0891, 0.0960, 0.1317, 0.1636, 0.1913, 0.2199, 0.2497, 0.2780, 0.3095, 0.3413, 0.3725, 0.4033, 0.4337, 0.4640, 0.4947, 0.5251, 0.5552, 0.5850, 0.6146, 0.6469, 0.6792, 0.7116, 0.7439, 0.7763, 0.8086, 0.8410, 0.8733, 0.9080, 0.9432]   # 1000 rpm
    - [0.0000, 0.0936, 0.1317, 0.1779, 0.2199, 0.2640, 0.3095, 0.3570, 0.4033, 0.4487, 0.4947, 0.5402, 0.5850, 0.6307, 0.6792, 0.7278, 0.7763, 0.8248, 0.8733, 0.9255, 0.9786, 1.0320, 1.0860, 1.1404, 1.1953, 1.2507, 1.3066, 1.3631, 1.4200, 1.4775]   # 1500 rpm
    - [0.0000, 0.0960, 0.1636, 0.2199, 0.2780, 0.3413, 0.4033, 0.4640, 0.5251, 0.5850, 0.6469, 0.7116, 0.7763, 0.8410, 0.9080, 0.9786, 1.0500, 1.1222, 1.1953, 1.2693, 1.3442, 1.4200, 1.4967, 1.5744, 1.6530, 1.7326, 1.8133, 1.8949, 1.9702, 2.0449]   # 2000 rpm
    - [0.0000, 0.1140, 0.1913, 0.2640, 0.3413, 0.4186, 0.4947, 0.5701, 0.6469, 0.7278, 0.8086, 0.8905, 0.9786, 1.0679, 1.1586, 1.2507, 1.3442, 1.4391, 1.5354, 1.6333, 1.7326, 1.8336, 1.9330, 2.0262, 2.1199, 2.2141, 2.3088, 2.4040, 2.4997, 2.5959]   # 2500 rpm
    - [0.0000, 0.1317, 0.2199, 0.3095, 0.4033, 0.4947, 0.5850, 0.6792, 0.7763, 0.8733, 0.9786, 1.0860, 1.1953, 1.3066, 1.4200, 1.5354, 1.6530, 1.7728, 1.8949, 2.0075, 2.1199, 2.2330, 2.3468, 2.4614, 2.5767, 2.6927, 2.8095, 2.9270, 3.0453, 3.1644]   # 3000 rpm
    - [0.0000, 0.1482, 0.2497, 0.3570, 0.4640, 0.5701, 0.6792, 0.7924, 0.9080, 1.0320, 1.1586, 1.2879, 1.4200, 1.5549, 1.6927, 1.8336, 1.9702, 2.1011, 2.2330, 2.3659, 2.4997, 2.6346, 2.7705, 2.9074, 3.0453, 3.1843, 3.3244, 3.4656, 3.6078, 3.7512]   # 3500 rpm
    - [0.0000, 0.1636, 0.2780, 0.4033, 0.5251, 0.6469, 0.7763, 0.9080, 1.0500, 1.1953, 1.3442, 1.4967, 1.6530, 1.8133, 1.9702, 2.1199, 2.2709, 2.4231, 2.5767, 2.7315, 2.8878, 3.0453, 3.2043, 3.3646, 3.5264, 3.6896, 3.8542, 4.0204, 4.1880, 4.3571]   # 4000 rpm
    - [0.0000, 0.1779, 0.3095, 0.4487, 0.5850, 0.7278, 0.8733, 1.0320, 1.1953, 1.3631, 1.5354, 1.7126, 1.8949, 2.0636, 2.2330, 2.4040, 2.5767, 2.7510, 2.9270, 3.1048, 3.2843, 3.4656, 3.6487, 3.8336, 4.0204, 4.2090, 4.3996, 4.5921, 4.7867, 4.9832]   # 4500 rpm
    - [0.0000, 0.1913, 0.3413, 0.4947, 0.6469, 0.8086, 0.9786, 1.1586, 1.3442, 1.5354, 1.7326, 1.9330, 2.1199, 2.3088, 2.4997, 2.6927, 2.8878, 3.0849, 3.2843, 3.4858, 3.6896, 3.8956, 4.1040, 4.3147, 4.5278, 4.7433, 4.9612, 5.1817, 5.2083, 5.2083]   # 5000 rpm
    - [0.0000, 0.1964, 0.3538, 0.5130, 0.6728, 0.8410, 1.0213, 1.2100, 1.4048, 1.6057, 1.8133, 2.0150, 2.2103, 2.4078, 2.6075, 2.8095, 3.0137, 3.2203, 3.4292, 3.6405, 3.8542, 4.0705, 4.2893, 4.5106, 4.7346, 4.9612, 5.1906, 5.2083, 5.2083, 5.2083]   # 5200 rpm
  torque_max_nm: [142.0, 142.0, 142.0, 142.0, 142.0, 142.0, 142.0, 142.0, 135.6, 130.4]

motor_generator:
  # MG1 on the sun gear. FASTSim's one machine is 0.85-0.94 efficient over 0-100 % of
  # 53 kW [FS], 0.91-0.94 over the 10-80 % where it mostly works: 0.92 for both MGs.
  eta_mm: 0.92
  eta_gm: 0.92
  p_e_max_w: 45650.0      # 42 kW mechanical motoring [2016, commonly quoted MG1 class]; it must carry 1/(1+Z) of the engine's torque
  speed_max_radps: 1047.2 # MG1 10 000 rpm: with Z = 2.6 it bounds engine-off driving to 39.7 m/s (143 km/h); FASTSim forces its engine on above 38.0 m/s

mg2:
  eta_mm: 0.92
  eta_gm: 0.92
  p_e_max_w: 57610.0      # [FS] 53 kW mechanical: 57.61 kW x 0.92
  speed_max_radps: 675.0  # MG2 17 000 rpm through its 2.636 reduction [2016], taken on the ring: 66 m/s

planetary:
  z_ratio: 2.6            # [2016] ring 78 / sun 30 teeth

battery:
  e_cap_j: 2.7e6          # [FS] energy_capacity_joules; SOE is a fraction of it
  eta_bat: 0.97           # [FS] 0.98489 each way (eff_interp Constant), squared
  p_b_max_w: 100000.0     # FASTSim's 1 MW means no limit; the MGs bound P_b to ~104 kW, and the DP needs a step that cannot cross half the window
  soe0: 0.60
  soe_min: 0.25           # [FS] min_soc
  soe_max: 0.95           # [FS] max_soc

strategy:
  # config/sp_hev.yaml's setting (tuned there on NEDC, WLTC 3b, FTP-75), not tuned here.
  soe_ref: 0.60
  lambda0_gpj: 6.5e-5
  k_p_gpj: 6.0e-4
  k_i_gpjs: 2.0e-7
  kinetic_share: 0.3
  lambda_min_gpj: 0.0
  lambda_max_gpj: 2.0e-4
