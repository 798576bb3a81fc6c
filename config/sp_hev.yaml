# A series/parallel (power-split) hybrid, S/P-HEV, for Kessels et al. 2008,
# sec. II.C and V.B: a second-generation Toyota Prius (NHW20, 2004-2009) in
# the paper's layout (Fig. 2): engine on the planetary carrier, MG1 on the
# sun, MG2 and the drive train on the ring, one final drive (11). The paper
# gives no S/P-HEV data: each value is a published figure of that car (named
# [NHW20]; commonly quoted press and spec-sheet figures, not re-checked here
# against Toyota's documents) or reasoned from one. SI units throughout.
# Model: hev_em/model/power_split.py; derivation: docs/topologies.md.
name: sp_hev_prius_class
topology: series_parallel
p_aux_w: 300.0            # P_L: as config/p_hev_midsize.yaml (ECU, pumps, fans, 12 V DC/DC), 200-400 W typical

chassis:
  mass_kg: 1400.0         # [NHW20] 1317 kg kerb + ~85 kg test load
  cd_a_m2: 0.58           # [NHW20] C_d 0.26 x A_d ~2.23 m^2 (1.725 m wide, 1.49 m high)
  c_r: 0.009              # low-rolling-resistance tyres of the class, 0.008-0.010
  rho_air_kgpm3: 1.20     # air at 20 C, sea level
  g_mps2: 9.81
  wheel_radius_m: 0.30    # [NHW20] 185/65 R15: 0.311 m unloaded, ~0.30 m dynamic rolling radius
  r_b: 0.60               # front-wheel share of braking power MG2 may recover, as the paper's P-HEV (front drive, ~60 % front brake balance)

transmission:
  final_drive: 4.113      # [NHW20] ring gear to wheels (counter gear and final gear); MG2 sits directly on the ring
  gear_ratios: [1.0]      # no gearbox: eq. (11) with the final drive as the only ratio (omega_d = ring speed)
  upshift_kmh: []

engine:
  # The (33) form of the map below, kept because the schema needs it: here only
  # h_f, density and idle speed are used (as the engine-on minimum speed).
  # Per speed f_1 is the map's fuel at zero torque and alpha_1, alpha_2 are
  # least-squares slopes below / above 0.85 P_max; the fitted alpha_1*h_f is
  # 2.34-2.43 (the Atkinson engine's marginal efficiency 1/2.37 ~ 42 %), held
  # at the schema's floor 2.40 (tools/make_sp_hev_engine_map.py prints them).
  h_f_jpg: 42600.0        # lower heating value of petrol (ADVISOR), J/g
  fuel_density_gpl: 749.0 # ADVISOR's petrol density, g/L
  idle_speed_radps: 104.7 # 1000 rpm: the lowest speed the Prius runs its engine at when it is on (engine-on minimum, (64))
  #              1000   1500   2000   2500   3000   3500   4000   4500   5000 rpm
  speed_radps:   [104.7, 157.1, 209.4, 261.8, 314.2, 366.5, 418.9, 471.2, 523.6]
  f1_gps:        [0.0763, 0.1209, 0.1713, 0.2286, 0.2940, 0.3690, 0.4552, 0.5544, 0.6687]
  alpha1_hf:     [2.40, 2.40, 2.40, 2.40, 2.40, 2.40, 2.40, 2.40, 2.43]
  alpha2_hf:     [2.40, 2.40, 2.40, 2.40, 2.40, 2.40, 2.55, 2.76, 2.98]
  p_m2_fraction: [0.85, 0.85, 0.85, 0.85, 0.85, 0.85, 0.85, 0.85, 0.85]
  torque_max_nm: [95.0, 100.0, 104.0, 107.0, 110.0, 113.0, 115.0, 114.0, 109.0]
  # Engine starts (docs/engine_starts.md); 0 turns each off. A warm restart costs about the
  # fuel of 10 s of idling (Gaines, Rask, Keller, Argonne National Laboratory, "Which Is
  # Greener: Idle, or Stop and Restart?", TRB 2013; US DOE Fact of the Week 1239): here
  # 10 s x f_1 at idle (0.076 g/s above). An MG-cranked hybrid start needs less, so this is
  # on the safe side.
  start_fuel_g: 0.8
  # Shortest run after a start: production stop-start and hybrid logic keep a started engine
  # running a few seconds (oil pressure, catalyst, a driver's change of mind); FASTSim's
  # min_fc_time_on rule does the same with 30-60 s in its vehicle files, a hysteresis for a
  # rule-based controller rather than a physical limit, so we keep the physical few seconds.
  min_on_s: 5.0
  # Shortest stop before a restart: the crankshaft runs down to rest (about 1-2 s) before
  # the starter or MG may crank it again.
  min_off_s: 2.0

engine_map:
  # [NHW20] 1.5 L 1NZ-FXE Atkinson-cycle engine: 57 kW at 5000 rpm (its limit
  # in the Prius), 115 N m at 4000-4200 rpm. A Willans line per speed
  # (tools/make_sp_hev_engine_map.py builds and prints this table; N in 1000 rpm):
  #   fuel = omega (tau + tau_fric + tau_pump) / (e_i h_f) * enrich
  #   tau_fric = fmep V_d / (4 pi), fmep = 0.70 + 0.10 N + 0.015 N^2 bar (Heywood 1988,
  #     ch. 13, lowered for a low-friction engine that never exceeds 5000 rpm)
  #   tau_pump = 3 N m (1 - tau/tau_max): little throttling (late intake-valve closing)
  #   e_i = 0.415 - 0.015 ((N - 2.5)/2.5)^2: indicated efficiency of a 13:1 expansion ratio
  #   enrich = 1 + 0.25 max(0, tau/tau_max - 0.9) clip((N - 3.5)/1.5, 0, 1): mild, stoichiometric engine
  # Result: best BSFC 226 g/kWh at ~1800 rpm and ~100 N m (published Prius
  # engine figures 225-235 g/kWh, ~37 % brake efficiency); 0.076 g/s
  # (0.37 L/h) at 1000 rpm and zero torque. Torque columns above full load use
  # the same formula (never reached; they only close the bilinear cells).
  # No fuel cut-off with the engine on: its least torque is 0 N m, at this idle fuel.
  speed_radps: [104.7, 157.1, 209.4, 261.8, 314.2, 366.5, 418.9, 471.2, 523.6]
  torque_nm: [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0, 110.0, 120.0]
  fuel_gps:
    - [0.0763, 0.1344, 0.1925, 0.2506, 0.3088, 0.3669, 0.4250, 0.4831, 0.5412, 0.5993, 0.6584, 0.7184, 0.7784]   # 1000 rpm
    - [0.1209, 0.2076, 0.2943, 0.3810, 0.4676, 0.5543, 0.6410, 0.7277, 0.8144, 0.9011, 0.9878, 1.0771, 1.1665]   # 1500 rpm
    - [0.1713, 0.2865, 0.4017, 0.5169, 0.6321, 0.7474, 0.8626, 0.9778, 1.0930, 1.2082, 1.3234, 1.4407, 1.5594]   # 2000 rpm
    - [0.2286, 0.3725, 0.5164, 0.6604, 0.8043, 0.9482, 1.0922, 1.2361, 1.3800, 1.5240, 1.6679, 1.8131, 1.9611]   # 2500 rpm
    - [0.2940, 0.4671, 0.6402, 0.8133, 0.9864, 1.1595, 1.3326, 1.5057, 1.6789, 1.8520, 2.0251, 2.1982, 2.3761]   # 3000 rpm
    - [0.3690, 0.5720, 0.7750, 0.9780, 1.1810, 1.3840, 1.5870, 1.7900, 1.9929, 2.1959, 2.3989, 2.6019, 2.8088]   # 3500 rpm
    - [0.4552, 0.6890, 0.9228, 1.1566, 1.3904, 1.6242, 1.8580, 2.0918, 2.3256, 2.5594, 2.7932, 3.0413, 3.3029]   # 4000 rpm
    - [0.5544, 0.8201, 1.0858, 1.3515, 1.6171, 1.8828, 2.1485, 2.4142, 2.6799, 2.9456, 3.2113, 3.5146, 3.8422]   # 4500 rpm
    - [0.6687, 0.9675, 1.2664, 1.5652, 1.8640, 2.1628, 2.4616, 2.7604, 3.0593, 3.3581, 3.6728, 4.0646, 4.4780]   # 5000 rpm
  torque_max_nm: [95.0, 100.0, 104.0, 107.0, 110.0, 113.0, 115.0, 114.0, 109.0]

motor_generator:
  # MG1 on the sun gear: generator for the engine's power and its starter.
  # 0.90 stands for the cycle-average efficiency of a PM machine with its
  # inverter (peak 0.95, lower at light load).
  eta_mm: 0.90
  eta_gm: 0.90
  p_e_max_w: 46000.0      # ~42 kW mechanical (the figure quoted for the Prius MG1): 46 kW x 0.90 motoring, 46/0.90 = 51 kW generating
  speed_max_radps: 1047.2 # [NHW20] MG1 limit 10 000 rpm: with Z = 2.6 it bounds the engine-off speed to ~106 km/h here (17)

mg2:
  # MG2 on the ring gear (traction, regenerative braking).
  eta_mm: 0.90
  eta_gm: 0.90
  p_e_max_w: 55500.0      # [NHW20] 50 kW mechanical: 55.5 kW x 0.90
  speed_max_radps: 628.3  # [NHW20] 6000 rpm on the ring: 165 km/h with f_r = 4.113 and w_r = 0.30 m (quoted top speed ~170 km/h)

planetary:
  z_ratio: 2.6            # [NHW20] power-split set: ring 78 teeth / sun 30 teeth, eq. (18)

battery:
  # [NHW20] NiMH pack, 168 cells, 201.6 V x 6.5 Ah = 1.31 kWh nominal.
  e_cap_j: 4.717e6        # 201.6 V x 6.5 Ah x 3600 s: the nominal energy; SOE is a fraction of it
  eta_bat: 0.90           # round trip at the cycle-average 3-6 kW of a Prius pack (~0.3 ohm: ~2-4 % per way; worse near 20 kW)
  p_b_max_w: 21000.0      # [NHW20] ~21 kW pack power, taken for charge and discharge
  soe0: 0.60              # middle of the usable window
  soe_min: 0.40           # the Prius uses roughly 40-80 % of the nominal charge: ~0.52 kWh usable
  soe_max: 0.80

strategy:
  # Gains scanned (33 sets, kinetic_share 0-0.5, k_p 2e-4..8e-4, k_i 0..5e-7) on the
  # three cycles the tests hold them to (NEDC, WLTC 3b, FTP-75); this set ends all
  # three within 1.1 % SOE of soe_ref at ~0.5-0.9 % more corrected fuel than Sim3.
  soe_ref: 0.60
  lambda0_gpj: 6.5e-5     # s = lambda*h_f ~ 2.8: Sim3's constant lambda is 6.50-6.60e-5 on NEDC, WLTC 3b, FTP-75
  k_p_gpj: 6.0e-4         # +0.05 SOE error -> +3e-5 g/J (half of lambda0): small bandwidth [paper, V.C]
  k_i_gpjs: 2.0e-7        # integral time K_P/K_I = 3000 s, longer than a cycle: slow drift only
  kinetic_share: 0.3      # SOE_ref lowered by 30 % of the kinetic energy over E_cap (0.05 SOE at 30 m/s): what braking returns (extension of (71))
  lambda_min_gpj: 0.0
  lambda_max_gpj: 2.0e-4
  # ecms-api, the adaptive PI (docs/lambda_adaptation.md (A1)-(A8)): one setting for all
  # three cars, tuned on the six bundled cycles only (tools/tune_lambda.py, rounds 2 and 4)
  api_tau_s: 100.0        # (A5) K_P = T_b / tau, T_b = E_cap / P_b,max
  api_ti_s: 0.0           # (A5) no integral: the horizon estimate (A7) finds the drive's lambda
  api_horizon_s: 1800.0   # (A7) T_h, forgetting time of the charge-neutral lambda estimate
  api_mech_share: 0.35    # (A1) share of m v^2/2 that comes back (physics, not tuned)
  api_pot_share: 0.0      # (A2) off: with no map the road ahead is as likely to rise as fall
  api_decel_mps2: 1.0     # (A1) deceleration of a typical stop
  api_height_tau_s: 900.0 # (A2) a climb's energy is expected back for ~15 min
  api_band_soe: 0.015     # (A8) beyond this error the P term acts from the law's band edge (tuned, round 4)
  api_band_tol: 0.1       # (A8) a band ends where P_s moves by 0.1 P_b,max
  # Engine starts in the law (docs/engine_starts.md (E4)-(E6)), tuned on the six
  # bundled cycles only (tools/tune_starts.py); with free starts none of them acts.
  start_horizon_s: 10.0   # (E4)-(E5) T_a: a switch is taken as kept this long (at least its minimum time)
  start_share: 0.5        # (E4)-(E5) a: the start's share of a start fuel, the stop takes 1 - a
