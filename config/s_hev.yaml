# A series hybrid (S-HEV) of the range-extender class for Kessels et al. 2008,
# sec. II and V.A: a mid-size car whose 1.5 L petrol engine drives only a
# generator, running on its e-line (2)-(4); a traction motor alone drives the
# wheels through a fixed reduction (11). The paper gives no S-HEV data: every
# value below is a documented figure of the class or reasoned from one.
# SI units throughout. Model: hev_em/model/series_hybrid.py.
name: s_hev_range_extender
topology: series
p_aux_w: 300.0            # P_L: as config/p_hev_midsize.yaml (ECU, pumps, fans), 200-400 W typical

chassis:
  mass_kg: 1500.0         # mid-size car with a 1.5 L engine, generator, 90 kW motor and a 3 kWh pack: ~1400 kg kerb + 100 kg test load
  cd_a_m2: 0.64           # C_d 0.29 x A_d 2.2 m^2, a current mid-size hatch/saloon
  c_r: 0.010              # low-rolling-resistance tyres usual on hybrids, 0.008-0.011
  rho_air_kgpm3: 1.20     # air at 20 C, sea level
  g_mps2: 9.81
  wheel_radius_m: 0.31    # 205/55 R16 dynamic rolling radius
  r_b: 0.60               # front-wheel share of braking the traction motor may recover, as the paper's P-HEV

transmission:
  final_drive: 8.0        # single reduction of a ~12 000 rpm traction motor (Leaf 8.19, i3 9.7): 150 km/h at ~10 300 rpm
  gear_ratios: [1.0]      # no gearbox: eq. (11) with the final drive as the only ratio
  upshift_kmh: []

engine:
  # The (33) form of this engine, for h_f, density and idle speed and for
  # reference: per speed, f_1 is the map's fuel at zero torque, alpha_1 and
  # alpha_2 least-squares slopes below and above P_m2 = 0.85 P_max(omega)
  # (tools/make_s_hev_engine_map.py prints them). The S-HEV itself uses the
  # 2-D map below and its e-line. The e-line in the (33) form (speed free, so
  # one line for all P_m; least squares on 0 <= P_m <= 65.2 kW, the generator's
  # range, with the best P_m2):
  #   f_1 = 0.0880 g/s, alpha_1*h_f = 2.78, alpha_2*h_f = 3.50, P_m2 = 39.8 kW
  #   (3150 rpm), max error 0.052 g/s. The model uses the convex fit of
  #   hev_em/model/engine_map.py instead: 8 segments up to 65.2 kW, max error
  #   0.0047 g/s (0.6 %).
  h_f_jpg: 42600.0        # lower heating value of petrol (ADVISOR), J/g
  fuel_density_gpl: 749.0 # ADVISOR's petrol density, g/L
  idle_speed_radps: 83.8  # 800 rpm, the e-line's low end
  #              800    1000   1500   2000   2500   3000   3500   4000   4500   5000   5500   6000 rpm
  speed_radps:   [83.8, 104.7, 157.1, 209.4, 261.8, 314.2, 366.5, 418.9, 471.2, 523.6, 576.0, 628.3]
  f1_gps:        [0.0880, 0.1120, 0.1764, 0.2489, 0.3313, 0.4260, 0.5355, 0.6628, 0.8116, 0.9865, 1.1934, 1.4398]
  alpha1_hf:     [2.51, 2.50, 2.46, 2.44, 2.43, 2.43, 2.44, 2.47, 2.50, 2.55, 2.62, 2.70]
  alpha2_hf:     [3.36, 3.34, 3.29, 3.26, 3.25, 3.26, 3.28, 3.32, 3.38, 3.47, 3.58, 3.73]
  p_m2_fraction: [0.85, 0.85, 0.85, 0.85, 0.85, 0.85, 0.85, 0.85, 0.85, 0.85, 0.85, 0.85]
  torque_max_nm: [105.0, 115.0, 125.0, 132.0, 137.0, 140.0, 142.0, 143.0, 140.0, 136.0, 130.0, 120.0]
  # Engine starts (docs/engine_starts.md); 0 turns each off. A warm restart costs about the
  # fuel of 10 s of idling (Gaines, Rask, Keller, Argonne National Laboratory, "Which Is
  # Greener: Idle, or Stop and Restart?", TRB 2013; US DOE Fact of the Week 1239): here
  # 10 s x f_1 at idle (0.088 g/s above). An MG-cranked hybrid start needs less, so this is
  # on the safe side.
  start_fuel_g: 0.9
  # Shortest run after a start: production stop-start and hybrid logic keep a started engine
  # running a few seconds (oil pressure, catalyst, a driver's change of mind); FASTSim's
  # min_fc_time_on rule does the same with 30-60 s in its vehicle files, a hysteresis for a
  # rule-based controller rather than a physical limit, so we keep the physical few seconds.
  min_on_s: 5.0
  # Shortest stop before a restart: the crankshaft runs down to rest (about 1-2 s) before
  # the starter or MG may crank it again.
  min_off_s: 2.0

engine_map:
  # 1.5 L naturally aspirated port-injected petrol engine, Willans-style
  # (tools/make_s_hev_engine_map.py builds and prints this table):
  #   fuel = (tau + tau_fric + tau_pump) * omega / (e_i * h_f) * enrich
  #   tau_fric = fmep * V_d / (4 pi), fmep = 0.97 + 0.15 N + 0.02 N^2 bar (N in 1000 rpm;
  #     Heywood 1988, ch. 13, with the N^2 term lowered from 0.05 for a modern engine)
  #   tau_pump = 4 N m * (1 - tau/tau_max): throttling, gone at full load
  #   e_i = 0.40 - 0.02 ((N - 2.8)/2.2)^2: indicated efficiency, best at mid speed
  #   enrich = 1 + 0.3 max(0, tau/tau_max - 0.85): mixture enrichment near full load
  # Result: idle 0.088 g/s (0.42 L/h at 800 rpm), best BSFC 245 g/kWh at
  # 1500-2500 rpm and ~85 % load (the 240-250 g/kWh island of the class),
  # 75 kW at 6000 rpm, 143 N m at 4000 rpm. Torque rows above full load are
  # the same formula (never reached; they only make the bilinear cells complete).
  speed_radps: [83.8, 104.7, 157.1, 209.4, 261.8, 314.2, 366.5, 418.9, 471.2, 523.6, 576.0, 628.3]
  torque_nm: [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0, 110.0, 120.0, 130.0, 140.0, 150.0]
  fuel_gps:
    - [0.0880, 0.1374, 0.1867, 0.2360, 0.2853, 0.3347, 0.3840, 0.4333, 0.4827, 0.5331, 0.5992, 0.6691, 0.7429, 0.8197, 0.8994, 0.9820]   # 800 rpm
    - [0.1120, 0.1733, 0.2347, 0.2961, 0.3574, 0.4188, 0.4802, 0.5416, 0.6029, 0.6643, 0.7299, 0.8122, 0.8988, 0.9899, 1.0843, 1.1821]   # 1000 rpm
    - [0.1764, 0.2672, 0.3580, 0.4489, 0.5397, 0.6305, 0.7213, 0.8121, 0.9029, 0.9938, 1.0846, 1.1860, 1.3080, 1.4360, 1.5700, 1.7085]   # 1500 rpm
    - [0.2489, 0.3689, 0.4888, 0.6088, 0.7288, 0.8488, 0.9687, 1.0887, 1.2087, 1.3287, 1.4487, 1.5686, 1.7186, 1.8818, 2.0536, 2.2319]   # 2000 rpm
    - [0.3313, 0.4806, 0.6299, 0.7792, 0.9285, 1.0778, 1.2271, 1.3764, 1.5257, 1.6750, 1.8243, 1.9736, 2.1393, 2.3396, 2.5477, 2.7658]   # 2500 rpm
    - [0.4260, 0.6052, 0.7844, 0.9636, 1.1427, 1.3219, 1.5011, 1.6802, 1.8594, 2.0386, 2.2178, 2.3969, 2.5816, 2.8202, 3.0665, 3.3261]   # 3000 rpm
    - [0.5355, 0.7456, 0.9557, 1.1658, 1.3759, 1.5860, 1.7961, 2.0062, 2.2163, 2.4264, 2.6365, 2.8466, 3.0567, 3.3309, 3.6186, 3.9204]   # 3500 rpm
    - [0.6628, 0.9053, 1.1479, 1.3904, 1.6330, 1.8755, 2.1181, 2.3606, 2.6032, 2.8457, 3.0883, 3.3308, 3.5734, 3.8836, 4.2156, 4.5630]   # 4000 rpm
    - [0.8116, 1.0885, 1.3654, 1.6423, 1.9192, 2.1961, 2.4731, 2.7500, 3.0269, 3.3038, 3.5807, 3.8576, 4.1434, 4.5154, 4.8993, 5.3038]   # 4500 rpm
    - [0.9865, 1.3004, 1.6144, 1.9283, 2.2422, 2.5562, 2.8701, 3.1840, 3.4980, 3.8119, 4.1259, 4.4398, 4.7999, 5.2286, 5.6753, 6.1420]   # 5000 rpm
    - [1.1934, 1.5477, 1.9020, 2.2562, 2.6105, 2.9648, 3.3191, 3.6734, 4.0277, 4.3819, 4.7362, 5.0905, 5.5642, 6.0600, 6.5843, 7.1254]   # 5500 rpm
    - [1.4398, 1.8384, 2.2370, 2.6356, 3.0342, 3.4328, 3.8314, 4.2300, 4.6286, 5.0272, 5.4258, 5.9409, 6.5031, 7.0999, 7.7173, 8.3553]   # 6000 rpm
  torque_max_nm: [105.0, 115.0, 125.0, 132.0, 137.0, 140.0, 142.0, 143.0, 140.0, 136.0, 130.0, 120.0]

motor_generator:
  # The traction motor: a permanent-magnet synchronous machine of the class
  # (Nissan Leaf 80 kW, BMW i3 125 kW); 0.90 stands for its cycle-average
  # efficiency with the inverter (peak 0.95-0.96, lower at light load).
  eta_mm: 0.90
  eta_gm: 0.90
  p_e_max_w: 100000.0     # 100 kW electric: 90 kW at the shaft motoring (US06 peaks at 80 kW for this car), 111 kW regenerating

generator:
  # Generator on the crankshaft, run near its best region by the e-line
  # (0.92 with the inverter; the i3 REx and Nissan e-Power use PMSMs of
  # 25-60 kW). Its limit is below the engine's 75 kW: P_gm <= 65.2 kW.
  eta_mm: 0.92            # unused: the generator never motors the engine
  eta_gm: 0.92            # eq. (9)
  p_e_max_w: 60000.0

battery:
  # Li-ion HEV pack, 20 Ah x 300 V = 6 kWh nominal; E_cap per (72) takes half
  # of it as effective (3 kWh), the SOE window 0.30-0.90 then leaves 1.8 kWh
  # usable: three times the P-HEV's 0.28 kWh, the range of charge-sustaining
  # series hybrids (Nissan e-Power 1.5-2.1 kWh).
  e_cap_j: 1.08e7
  eta_bat: 0.90           # round trip of a Li-ion HEV pack at cycle power (0.90-0.95)
  p_b_max_w: 50000.0      # 2.5C on 20 Ah, charge and discharge (HEV cells allow 10C+; the pack's cooling and the car's class set this)
  soe0: 0.60
  soe_min: 0.30
  soe_max: 0.90

strategy:
  soe_ref: 0.60           # middle of the window
  # Tuned once for NEDC, WLTC 3b and FTP-75 together (the same gains for all):
  # with these K_P, K_I the end SOE stays within 2 % of SOE_ref for every
  # lambda0 in 7.2e-5 .. 7.5e-5 g/J; lambda0 sits in the middle of that range.
  lambda0_gpj: 7.3e-5     # lambda*h_f = 3.11 ~ the e-line's slope 2.9 over eta_gm*eta_plus = 0.87; Sim3 finds 7.34-7.64e-5 on the three cycles
  k_p_gpj: 1.0e-4         # +0.1 SOE error -> +1e-5 g/J (14 % of lambda0): small bandwidth [paper, V.C]
  k_i_gpjs: 5.0e-8        # integral time K_P/K_I = 2000 s, longer than a cycle: slow drift only
  kinetic_share: 0.0      # off: the pack takes a 120 km/h stop (0.83 MJ, 60 % recovered) within 5 % SOE; 0.25 made the end SOE no better here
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
