# A 5 mm logarithmic sweep 0.5 -> 25 Hz over 30 s (frequency-response runs).
scenario:
  name: chirp
  description: "5 mm log sweep 0.5 -> 25 Hz over 30 s from t = 1 s"
  duration_s: 32.0
  road:
    type: chirp
    amplitude_m: 0.005
    start_frequency_hz: 0.5
    end_frequency_hz: 25.0
    sweep_duration_s: 30.0
    sweep: logarithmic     # linear | logarithmic
    start_time_s: 1.0
    fade_in_s: 0.5
