# Semi-active laws' gains (runtime.strategies.load_semi_active_gains; docs/controller.md "Semi-active
# strategies"). Tuned on the criterion J_v of docs/method.md Section 2 with the comfort weighting
# v = [10.0, 10.0, 1.0, 1.0], each term over the passive car's (passive: J_v = 22), on equivalent gains
# (output spectrum over road spectrum) of the 1 ms closed-loop simulation (design/semi_active.py):
# white z_r over 0-40 Hz, RMS 0.005 m, 300 s, seed 1, Welch segments 10 s,
# damper config/vehicle/semi_active_damper.yaml. Reproduce (about 2 minutes):
#   python -m suspension_control.design.semi_active --output config/controllers/semi_active.yaml
#
# strategy                    I_zs_acc_4_30       I_zs_0_5     I_zus_0_20    I_zdef_0_20      J_v
# passive (simulated)            1993.82115        2.63355        5.41260        5.76885   22.000
# semi_clipped                   2003.42885        1.99685        5.42309        5.58815   19.601
# semi_lpv                       2016.84113        1.55977        5.37842        5.39521   17.967
# semi_skyhook_two_state         2401.17342        1.53428        4.88638        4.70961   19.588
# semi_skyhook_continuous        1433.25742        1.16138        8.34710        8.42180   14.600
# semi_add                       1357.24055        3.36841        8.65589        9.20654   22.793
# semi_sh_add                    1552.09792        1.33053        7.41334        7.44955   15.498
# passive (frequency domain)     1978.66294        2.63499        5.43039        5.77600
# sweep of c_sky [N s/m]: J_v:
#   500: 30.215, 707: 29.127, 1000: 27.865, 1414: 26.235, 2000: 24.402
#   2828: 22.164, 4000: 20.048, 5657: 18.079, 8000: 16.399, 11314: 15.054
#   16000: 14.600, 22627: 15.104, 32000: 15.853, 45255: 16.835, 64000: 17.653
# sweep of alpha [s] (crossover [Hz]): J_v:
#   0.3183 (0.50): 20.362, 0.2251 (0.71): 19.620, 0.1592 (1.00): 19.001, 0.1125 (1.41): 18.104, 0.0796 (2.00): 17.346
#   0.0563 (2.83): 16.630, 0.0398 (4.00): 16.028, 0.0281 (5.66): 15.719, 0.0199 (8.00): 15.498, 0.0141 (11.31): 15.505
#   0.0099 (16.00): 15.746, 0.0070 (22.63): 16.348, 0.0050 (32.00): 17.028
semi_active:
  c_sky_n_s_m: 16000   # semi_skyhook_continuous: the sky damping
  alpha_s: 0.0198944   # semi_sh_add: crossover 1 / (2 pi alpha) = 8 Hz
