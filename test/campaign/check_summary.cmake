# cmake -P script: checks the headline claims of a quick campaign run from its summary.json.
file(READ ${SUMMARY} json)
function(expect key op limit)
  string(JSON value GET "${json}" ${key})
  if(op STREQUAL "GE" AND value LESS limit)
    message(FATAL_ERROR "${key} = ${value}, expected >= ${limit}")
  elseif(op STREQUAL "LE" AND value GREATER limit)
    message(FATAL_ERROR "${key} = ${value}, expected <= ${limit}")
  endif()
  message(STATUS "${key} = ${value} (${op} ${limit})")
endfunction()
expect(hover_mars_min_survival_s GE 20)          # MARS survives every attack in hover
expect(mars_worst_response_s LE 0.05)            # detection within 50 ms
expect(mars_worst_tdr_at_far001 GE 0.95)         # true detection at 1% false alarms
foreach(a AR-DoS AR-Side-Swing AR-Switch EMI-Saturation)
  expect(tracking_complete_fraction_${a} GE 1)   # the tracking mission completes under attack
  expect(hover_survival_s_LPF_${a} GE 0)         # present for every baseline
endforeach()
expect(realcase_crashed_emi_bursts LE 0)
expect(realcase_alarms_wind LE 0)                # no false alarm in 3 m/s wind with gusts
expect(trials GE 70)
# issue 18: clean flight in wind, stealthy bias ramps, the paper's attacks in wind
expect(falsealarm_alarms LE 0)                   # no false alarm over the mission mix at 0, 3 and 6 m/s
expect(falsealarm_crashed LE 0)
expect(stealth_failures LE 0)                    # every ramp caught before 1 m of deviation, or harmless
expect(stealth_undetected_crashes LE 0)
expect(wind_survived_hover_AR-DoS GE 1)          # AR-DoS in 3 m/s wind with turbulence
expect(wind_back_to_nominal_hover_AR-DoS GE 1)   # and back to the IMU after it
expect(wind_position_rmse_hover_AR-DoS LE 0.15)
expect(wind_complete_tracking_AR-DoS GE 1)
# attack shapes off the paper's four: one sensor only, weak, low-frequency, bursts, rare bit flips, held packets
expect(shapes_crashed LE 0)
expect(shapes_missed LE 0)                       # every shape alarmed
expect(shapes_incomplete LE 0)                   # hover and tracking complete under each
expect(shapes_not_back LE 0)                     # and the policy back on the IMU after it
expect(shapes_worst_signal_delay_s LE 0.05)      # resonance and saturation shapes within 50 ms
# issue 19: sensor faults
expect(faults_imu_min_survived GE 1)             # single IMU gaps 0.05-5 s, periodic losses to 50% duty
expect(faults_imu_worst_alarm_delay_s LE 0.05)   # the alarm within 0.05 s of a gap longer than 0.05 s
expect(faults_imu_missed_alarms LE 0)
expect(faults_tach_min_survived GE 1)            # one tachometer zero, stuck, noisy or lost, per rotor
expect(faults_hexa_tach_min_survived GE 1)
expect(faults_tach_alarms_healthy_imu LE 0)      # and no hand-over to a wrong estimate
expect(faults_clean_outage_alarms LE 0)          # GPS lost in normal flight: no alarm
expect(faults_clean_outage_min_survived GE 1)
expect(faults_jammed_missed_alarms LE 0)          # GPS jammed 0.5 s before an AR-DoS: still alarmed
expect(faults_jammed_worst_alarm_delay_s LE 0.05)
expect(faults_late_fixes_min_survived GE 1)      # fixes 100 ms late at the delayed horizon: AR-DoS survived
expect(faults_late_fixes_missed_alarms LE 0)
expect(faults_late_fixes_worst_alarm_delay_s LE 0.05)
expect(faults_late_fixes_false_alarms LE 0)      # and clean random way-points raise no alarm
expect(faults_late_fixes_magnetometer_false_alarms LE 0)  # nor with a magnetometer's readings of now held too
expect(faults_gnss_false_alarms LE 0)             # GNSS-grade fixes (5-10 Hz, 0.3-0.7 m) at mocap sigmas: no alarm
expect(faults_gnss_missed_alarms LE 0)           # and an AR-DoS alarmed within 0.05 s and survived
expect(faults_gnss_worst_alarm_delay_s LE 0.05)
expect(faults_gnss_min_survived GE 1)
expect(faults_compass_jump_false_alarms LE 0)   # a compass 90 deg off for 10 s (quick): no false alarm
expect(faults_compass_jump_min_survived GE 1)    # and every flight survives, with or without AR-DoS
expect(faults_compass_drift_false_alarms LE 0)  # a compass drifting to 90 deg over 10 s, held out (HeadingVote)
expect(faults_compass_drift_min_survived GE 1)   # hover and way-points survive (0 of 12 before)
expect(faults_magnetometer_jump_false_alarms LE 0)  # a magnetometer's field turned 90 deg about the vertical
expect(faults_magnetometer_jump_min_survived GE 1)
expect(faults_outage_magnetometer_held_5s GE 1)  # GPS out under attack, magnetometer kept: tilt within 5 deg for 5 s
