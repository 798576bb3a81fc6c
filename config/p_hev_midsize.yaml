# Default vehicle: the mild parallel HEV of Kessels et al. 2008, sec. VI.
# Values the paper states are marked [paper]; the rest stand in for its lost
# Table I and are documented mid-size-car figures, each with its reasoning.
# SI units throughout.
name: p_hev_midsize
topology: parallel
p_aux_w: 300.0            # P_L: base electric load of a mid-size car (ECU, pumps, fans, low beam off), 200-400 W typical

chassis:
  mass_kg: 1450.0         # 2.0 L mid-size saloon (Mondeo/Passat class, 2005): ~1350 kg kerb + 100 kg test load (NEDC reference mass rule)
  cd_a_m2: 0.66           # C_d 0.30 x A_d 2.2 m^2, typical of the class
  c_r: 0.011              # rolling resistance of passenger-car tyres on asphalt, 0.009-0.013
  rho_air_kgpm3: 1.20     # air at 20 C, sea level
  g_mps2: 9.81
  wheel_radius_m: 0.31    # 205/55 R16 dynamic rolling radius
  r_b: 0.60               # [paper] front-wheel share of braking power that R may recover

transmission:
  final_drive: 4.06       # f_r of a 2.0 L front-drive manual of the class
  gear_ratios: [3.58, 2.04, 1.32, 0.95, 0.76]   # 5-speed manual, 1st..5th
  upshift_kmh: [15.0, 35.0, 50.0, 70.0]         # speed rule where a cycle has no schedule (NEDC's own shift speeds)
  downshift_gap_kmh: 5.0

engine:
  # 2.0 L SI engine [paper] in the form of eq. (33). Sources: DPM's Willans
  # engine (drag torque 22-30 N m, internal efficiency 0.42-0.45, i.e.
  # alpha*h_f = 1/e = 2.2-2.4 on indicated power; brake-side slopes of SI engines
  # are a little steeper, 2.4-2.65 here, least at mid speed as in real maps) and
  # ADVISOR FC_SI95 (95 kW at 6000 rpm, ~245 g/kWh best BSFC).
  h_f_jpg: 42600.0        # lower heating value of petrol (ADVISOR), J/g
  fuel_density_gpl: 749.0 # ADVISOR's petrol density, g/L
  idle_speed_radps: 83.8  # 800 rpm
  #              800    1000   1500   2000   2500   3000   3500   4000   4500   5000   5500   6000 rpm
  speed_radps:   [83.8, 104.7, 157.1, 209.4, 261.8, 314.2, 366.5, 418.9, 471.2, 523.6, 575.9, 628.3]
  # f_1 = T_drag(omega) * omega * alpha_1: friction + pumping torque of a 2.0 L SI
  # engine at zero load, 28 N m at idle (fmep ~1.8 bar) rising to 50 N m at 6000 rpm.
  # At idle this gives 0.141 g/s = 0.68 L/h, the idle consumption of a 2.0 L petrol car.
  f1_gps:        [0.1410, 0.1727, 0.2631, 0.3583, 0.4591, 0.5890, 0.7347, 0.8987, 1.1105, 1.3477, 1.6168, 1.9542]
  alpha1_hf:     [2.56, 2.51, 2.46, 2.43, 2.41, 2.42, 2.44, 2.47, 2.51, 2.55, 2.60, 2.65]
  alpha2_hf:     [3.30, 3.30, 3.30, 3.35, 3.40, 3.45, 3.50, 3.55, 3.60, 3.60, 3.60, 3.60]   # enrichment near full load
  p_m2_fraction: [0.80, 0.80, 0.80, 0.80, 0.80, 0.80, 0.80, 0.80, 0.80, 0.80, 0.80, 0.80]  # P_m2 near maximum power [paper]
  torque_max_nm: [120.0, 140.0, 165.0, 180.0, 188.0, 192.0, 193.0, 190.0, 185.0, 178.0, 168.0, 155.0]  # 97 kW at 6000 rpm, 193 N m peak
  # Engine starts (docs/engine_starts.md); 0 turns each off. A warm restart costs about the
  # fuel of 10 s of idling (Gaines, Rask, Keller, Argonne National Laboratory, "Which Is
  # Greener: Idle, or Stop and Restart?", TRB 2013; US DOE Fact of the Week 1239): here
  # 10 s x f_1 at idle (0.141 g/s above). An MG-cranked hybrid start needs less, so this is
  # on the safe side.
  start_fuel_g: 1.4
  # Shortest run after a start: production stop-start and hybrid logic keep a started engine
  # running a few seconds (oil pressure, catalyst, a driver's change of mind); FASTSim's
  # min_fc_time_on rule does the same with 30-60 s in its vehicle files, a hysteresis for a
  # rule-based controller rather than a physical limit, so we keep the physical few seconds.
  min_on_s: 5.0
  # Shortest stop before a restart: the crankshaft runs down to rest (about 1-2 s) before
  # the starter or MG may crank it again.
  min_off_s: 2.0

motor_generator:
  eta_mm: 0.80            # [paper] motor mode
  eta_gm: 0.80            # [paper] generator mode
  p_e_max_w: 5000.0       # [paper] 5 kW electric, so -4000 W <= P_em <= 6250 W

battery:
  e_cap_j: 2.0e6          # [paper] eq. (72): 0.5 * 3600 * 30 Ah * 36 V ~ 2.0 MJ effective
  eta_bat: 0.85           # [paper] round trip
  p_b_max_w: 5000.0       # [paper] 5 kW, charge and discharge
  soe0: 0.75              # [paper] every run starts at 75 %
  soe_min: 0.40           # guard band inside the effective window (our choice; the paper gives none)
  soe_max: 0.90

strategy:
  soe_ref: 0.75           # [paper]
  lambda0_gpj: 7.0e-5     # equivalence factor s = lambda*h_f ~ 3.0, the usual ECMS range 2.5-3.5
  k_p_gpj: 2.0e-4         # +0.1 SOE error -> +2e-5 g/J (a quarter of lambda0): small bandwidth [paper, V.C]
  k_i_gpjs: 1.0e-7        # integral time K_P/K_I = 2000 s, longer than a cycle: slow drift only
  kinetic_share: 0.35     # SOE_ref lowered by 35 % of the kinetic energy (m v^2/2 / E_cap): what braking returns (extension of (71), 0 = off)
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
