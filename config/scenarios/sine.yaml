# A 1 cm sine road at 1.5 Hz (near the body resonance), faded in over 1 s.
scenario:
  name: sine
  description: "1 cm sine road at 1.5 Hz from t = 1 s"
  duration_s: 10.0
  road:
    type: sine
    amplitude_m: 0.01
    frequency_hz: 1.5
    start_time_s: 1.0
    fade_in_s: 1.0
