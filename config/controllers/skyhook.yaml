# Skyhook parameters tuned by the criterion J_v (docs/design.md). Written by `criterion --skyhook`.
skyhook:
  alpha: 0.9444444444444444
  c_sky_n_s_per_m: 12000.0
  law: u = -c_sky (alpha z_s' + (1 - alpha) z_def'), total actuator force [N]
  signals:
    z_s': chassis absolute vertical velocity [m/s]
    z_def': deflection rate z_s' - z_us' [m/s]
  tuning:
    criterion: J_v, v = {10, 10, 1, 1} (comfort), normalized over the grid
    grid:
      alpha:
      - 0.0
      - 1.0
      c_sky_n_s_per_m:
      - 200.0
      - 12000.0
      points: 19
    J_v: 2.530350306008813
    J_v_passive: 5.790340299280823
    terms_over_passive:
      I_zs_acc_4_30: 0.6949140594147699
      I_zs_0_5: 0.3022483141308672
      I_zus_0_20: 1.568310920770875
      I_zdef_0_20: 1.4723674038295222
    roadholding_optimum:
      alpha: 0.5
      c_sky_n_s_per_m: 9377.777777777777
