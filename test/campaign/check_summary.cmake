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
