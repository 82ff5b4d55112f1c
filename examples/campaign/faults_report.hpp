#pragma once
// Report section of the fault experiments (faults.hpp).
#include <algorithm>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "disturbance_report.hpp"
#include "faults.hpp"

namespace campaign {

inline void faultSection(const std::vector<Row>& rows, std::ostream& md, const Num& num) {
  // groups in the order they first appear
  std::vector<std::string> labels;
  for (const Row& r : rows)
    if (r.experiment == "faults" && std::find(labels.begin(), labels.end(), r.label) == labels.end())
      labels.push_back(r.label);
  md << "## Sensor faults\n\nIMU: EMI packet loss from 10 s (one gap, or the share of every second for 8 s), x500, "
        "hover 30 s "
        "or the 10 m tracking mission. Tachometer: one rotor's reading zero, stuck at its last value, noisy (100 "
        "rad/s) or "
        "missing (NaN) from 6 s of 20 s, rotor (seed - 1) mod N, with the motor commands given to MARS; \"AR-DoS\": "
        "the IMU "
        "attacked from 5 s to 15 s as well. Outage: AR-DoS from 10 s, GPS and compass, the compass alone or GPS "
        "alone (\"gps\": the heading kept; \"magnetometer/gps\": a 3-axis magnetometer, 1 deg of misalignment, in "
        "place of the compass) lost from 12 s, hover on the resilient estimate; \"normal\": the same outages (GPS "
        "alone, or GPS and compass) with a healthy "
        "IMU, "
        "hover or tracking; \"jammed\": GPS lost 0.5 s before an AR-DoS (the heading kept), back after the time "
        "given; \"late fixes\": the GPS that many ms late (stamped when measured), fused on arrival or at the "
        "resilient estimator's delayed horizon (AidingParams::fixDelayS), clean random way-points at 3 m/s with yaw "
        "steps for 90 s in 3 m/s of wind (alarms are false; \"+magnetometer\": a 3-axis magnetometer, its readings "
        "of now, in place of the compass) or AR-DoS from 10 s (tracking: 6 s) for 15 s; \"compass\": the heading "
        "wrong from 20 s to 30 s, off by the angle given (\"jump\"), by an error growing to it (\"drift\"), by it and "
        "right again every 1.5 s (\"switching\") or by half of it, then from 25 s by all of it (\"jump again\"), hover "
        "45 s or random way-points at 3 m/s with yaw steps for 60 s in 3 m/s of wind, \"AR-DoS\" from 15 s for 20 s "
        "(without it every alarm is false); \"magnetometer field\": the same flights with a 3-axis magnetometer "
        "whose field is turned about the vertical (as the compass faults), or has a horizontal field of the share "
        "given added, from 20 s "
        "to 30 s; \"gnss10\", \"gnss5\", \"gnss10-velocity\": a GNSS in place of motion capture (10 Hz, 0.3 m, "
        "0.1 m/s; 5 Hz, 0.7 m, 0.15 m/s; 10 Hz, 0.05 m, 0.3 m/s of white noise) with MARS at its motion-capture "
        "sigmas (0.05 m, 0.05 m/s: the fixes' noise is learned), clean or AR-DoS from 10 s (tracking and random "
        "way-points: 6 s) for 20 s, 3 m/s of wind. Alarm "
        "delay from the fault's start; RSE tilt error against the truth; \"held\": "
        "seconds from the outage's start until the RSE tilt error first exceeded 5 deg (the smallest over seeds; - if "
        "it "
        "never did).\n\n"
     << "| case | trials | survived | complete | alarm | alarm delay max, s | tachometer flagged | flag delay max, s | "
        "back to "
        "IMU | max RSE tilt error, deg | held, s |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  double imuMinSurvived = 1, imuWorstDelay = 0, tachMinSurvived = 1, tachAlarms = 0, tachUnflagged = 0,
         outageMinHeld = 1e9, headingMinHeld = 1e9, magMinHeld = 1e9;
  double hexaMinSurvived = 1, imuMissed = 0, cleanOutageAlarms = 0, cleanOutageMinSurvived = 1;
  double jammedWorstDelay = -1, jammedMissed = 0, jammedMinSurvived = 1;
  // late fixes: per latency, at the delayed horizon and on arrival
  double fieldJumpAlarms = 0, fieldJumpMinSurvived = 1, fieldAddedAlarms = 0, fieldAddedMinSurvived = 1;
  double fieldAgainAlarms = 0;  // a field turned again while held: known to alarm (docs/fault-tolerance.md)
  double compassJumpAlarms = 0, compassJumpMinSurvived = 1, compassDriftAlarms = 0, compassDriftMinSurvived = 1;
  double gnssAlarms = 0, gnssMissed = 0, gnssMinSurvived = 1, gnssWorstDelay = -1, gnssVelocityAlarms = 0;
  double lateMagAlarms = 0, lateAlarms = 0, lateMinSurvived = 1, lateWorstDelay = -1, lateMissed = 0, arrivalAlarms = 0,
         arrivalMinSurvived = 1;
  for (const std::string& l : labels) {
    int n = 0;
    const double surv = meanOf(rows, "faults", l, "survived", &n);
    double delayMax = -1, flagMax = -1, tiltMax = 0, held = 1e9;
    bool everAbove = false;
    for (const Row& r : rows) {
      if (r.experiment != "faults" || r.label != l) continue;
      delayMax = std::max(delayMax, r.v.at("alarm_delay_s"));
      flagMax = std::max(flagMax, r.v.at("flag_delay_s"));
      tiltMax = std::max(tiltMax, r.v.at("max_rse_tilt_err_deg"));
      if (r.v.at("rse_tilt_ok_s") >= 0) {
        everAbove = true;
        held = std::min(held, r.v.at("rse_tilt_ok_s"));
      }
    }
    const double alarm = meanOf(rows, "faults", l, "alarm"), flagged = meanOf(rows, "faults", l, "flagged");
    const bool isTach = l.find("tachometer") != std::string::npos, isOutage = l.find(" out ") != std::string::npos;
    const bool isImu = l.find("/imu ") != std::string::npos;
    md << "| " << l << " | " << n << " | " << sig(surv) << " | " << sig(meanOf(rows, "faults", l, "complete")) << " | "
       << sig(alarm) << " | " << (delayMax >= 0 ? sig(delayMax) : "-") << " | " << (isTach ? sig(flagged) : "-")
       << " | " << (isTach && flagMax >= 0 ? sig(flagMax) : "-") << " | "
       << sig(meanOf(rows, "faults", l, "back_to_nominal")) << " | " << sig(tiltMax) << " | "
       << (isOutage ? (everAbove ? sig(held) : "-") : "") << " |\n";
    if (isImu) {
      imuMinSurvived = std::min(imuMinSurvived, surv);
      if (l.find("gap 0.05 s") == std::string::npos) {  // the alarm is due within 0.05 s of a longer gap
        imuWorstDelay = std::max(imuWorstDelay, delayMax);
        imuMissed += (1.0 - alarm) * n;
      }
    }
    if (isTach) {
      const bool hexa = l.rfind("hexa", 0) == 0;
      if (hexa)
        hexaMinSurvived = std::min(hexaMinSurvived, surv);
      else
        tachMinSurvived = std::min(tachMinSurvived, surv);
      if (l.find("AR-DoS") == std::string::npos) tachAlarms += alarm * n;
      tachUnflagged += (1.0 - flagged) * n;
    }
    if (l.rfind("late fixes ", 0) == 0) {
      const bool horizon = l.find("delayed horizon") != std::string::npos;
      const bool clean = l.find(" random") != std::string::npos;
      double alarms = 0;
      for (const Row& r : rows)
        if (r.experiment == "faults" && r.label == l) alarms += std::max(r.v.at("alarms"), r.v.at("alarm"));
      if (horizon && clean) lateAlarms += alarms;
      if (horizon && l.find("+magnetometer/") != std::string::npos) lateMagAlarms += alarms;
      if (!horizon && clean) arrivalAlarms += alarms;
      if (horizon && !clean) {
        lateMinSurvived = std::min(lateMinSurvived, surv);
        lateWorstDelay = std::max(lateWorstDelay, delayMax);
        lateMissed += (1.0 - alarm) * n;
      }
      if (!horizon && !clean) arrivalMinSurvived = std::min(arrivalMinSurvived, surv);
    }
    if (l.rfind("compass ", 0) == 0) {
      const bool attacked = l.find("AR-DoS") != std::string::npos, drift = l.rfind("compass drift", 0) == 0;
      double alarms = 0;
      for (const Row& r : rows)
        if (r.experiment == "faults" && r.label == l) alarms += r.v.at("alarms");
      if (!attacked) (drift ? compassDriftAlarms : compassJumpAlarms) += alarms;
      double& minSurvived = drift ? compassDriftMinSurvived : compassJumpMinSurvived;
      minSurvived = std::min(minSurvived, surv);
    }
    if (l.rfind("magnetometer field ", 0) == 0) {
      double alarms = 0;
      for (const Row& r : rows)
        if (r.experiment == "faults" && r.label == l) alarms += r.v.at("alarms");
      const bool added = l.find(" added") != std::string::npos;
      const bool again = l.find(" jump again ") != std::string::npos;
      if (l.find("AR-DoS") == std::string::npos)
        (added ? fieldAddedAlarms : again ? fieldAgainAlarms : fieldJumpAlarms) += alarms;
      double& minSurvived = added ? fieldAddedMinSurvived : fieldJumpMinSurvived;
      minSurvived = std::min(minSurvived, surv);
    }
    if (l.rfind("gnss", 0) == 0) {
      const bool attacked = l.find("AR-DoS") != std::string::npos;
      const bool velocity = l.rfind("gnss10-velocity", 0) == 0;
      double alarms = 0;
      for (const Row& r : rows)
        if (r.experiment == "faults" && r.label == l) alarms += r.v.at("alarms");
      if (!attacked) (velocity ? gnssVelocityAlarms : gnssAlarms) += alarms;
      if (attacked && !velocity) {
        gnssMissed += (1.0 - alarm) * n;
        gnssWorstDelay = std::max(gnssWorstDelay, delayMax);
      }
      if (!velocity) gnssMinSurvived = std::min(gnssMinSurvived, surv);
    }
    if (l.rfind("jammed ", 0) == 0) {
      jammedWorstDelay = std::max(jammedWorstDelay, delayMax);
      jammedMissed += (1.0 - alarm) * n;
      jammedMinSurvived = std::min(jammedMinSurvived, surv);
    }
    if (isOutage && l.rfind("normal ", 0) == 0) {
      cleanOutageAlarms += alarm * n;
      cleanOutageMinSurvived = std::min(cleanOutageMinSurvived, surv);
    }
    if (isOutage && everAbove) {
      const double d = std::stod(l.substr(l.find(" out ") + 5));
      double* into = l.rfind("gps+compass", 0) == 0     ? &outageMinHeld
                     : l.rfind("gps out", 0) == 0       ? &headingMinHeld
                     : l.rfind("magnetometer/", 0) == 0 ? &magMinHeld
                                                        : nullptr;
      if (into && held < d) *into = std::min(*into, held);
    }
  }
  md << "\nA tachometer stuck at its value while the rotor barely changes is harmless and may go unflagged; a flagged "
        "rotor flies on the motor model until its tachometer agrees again for 1 s (docs/fault-tolerance.md).\n\n";
  num("faults_imu_min_survived", imuMinSurvived);
  num("faults_imu_worst_alarm_delay_s", imuWorstDelay);  // gaps longer than 0.05 s
  num("faults_imu_missed_alarms", imuMissed);
  num("faults_tach_min_survived", tachMinSurvived);
  num("faults_hexa_tach_min_survived", hexaMinSurvived);
  num("faults_tach_alarms_healthy_imu", tachAlarms);
  num("faults_tach_unflagged", tachUnflagged);
  // the shortest time the RSE tilt stayed within 5 deg of the truth in a GPS+compass outage it
  // did not outlast (-1: it held through every outage)
  num("faults_outage_endurance_s", outageMinHeld < 1e9 ? outageMinHeld : -1);
  // the same for GPS alone lost, the heading kept, and with a 3-axis magnetometer instead of the compass
  num("faults_outage_endurance_heading_s", headingMinHeld < 1e9 ? headingMinHeld : -1);
  num("faults_outage_endurance_magnetometer_s", magMinHeld < 1e9 ? magMinHeld : -1);
  // issue 19's goal per trial: with the magnetometer, outages of 5 s or more during which the RSE
  // tilt error stayed under 5 deg for at least 5 s (fraction of such trials), and survival
  double magHeld = 0, magTrials = 0, magSurvived = 0, magAll = 0;
  for (const Row& r : rows) {
    if (r.experiment != "faults" || r.label.rfind("magnetometer/", 0) != 0) continue;
    magSurvived += r.v.at("survived");
    ++magAll;
    const double d = std::stod(r.label.substr(r.label.find(" out ") + 5));
    if (d < 5) continue;
    const double held = r.v.at("rse_tilt_ok_s");
    magHeld += held < 0 || held >= 5;
    ++magTrials;
  }
  num("faults_outage_magnetometer_held_5s", magTrials > 0 ? magHeld / magTrials : -1);
  num("faults_outage_magnetometer_survived", magAll > 0 ? magSurvived / magAll : -1);
  // GPS (with or without the compass) lost in normal flight: alarms raised, and survival
  num("faults_clean_outage_alarms", cleanOutageAlarms);
  // the GPS jammed 0.5 s before an AR-DoS: the unaided residual must still alarm at once
  num("faults_jammed_worst_alarm_delay_s", jammedWorstDelay);
  num("faults_jammed_missed_alarms", jammedMissed);
  num("faults_jammed_min_survived", jammedMinSurvived);
  num("faults_clean_outage_min_survived", cleanOutageMinSurvived);
  // a compass 30-180 deg off for 10 s (a jump: AidingParams::headingJumpHoldUs), with a healthy
  // IMU (alarms are false) and under AR-DoS; and one drifting off to 90 deg over 10 s
  num("faults_compass_jump_false_alarms", compassJumpAlarms);
  num("faults_compass_jump_min_survived", compassJumpMinSurvived);
  num("faults_compass_drift_false_alarms", compassDriftAlarms);
  num("faults_compass_drift_min_survived", compassDriftMinSurvived);
  // a 3-axis magnetometer's field turned 45-90 deg about the vertical for 10 s
  // (MagnetometerParams::headingJump); and half or all of it added horizontally
  num("faults_magnetometer_jump_false_alarms", fieldJumpAlarms);
  num("faults_magnetometer_jump_min_survived", fieldJumpMinSurvived);
  num("faults_magnetometer_added_false_alarms", fieldAddedAlarms);
  // turned 90 deg, then 180 deg from 25 s (a second jump while held): not claimed
  num("faults_magnetometer_jump_again_false_alarms", fieldAgainAlarms);
  num("faults_magnetometer_added_min_survived", fieldAddedMinSurvived);
  // fixes 20-200 ms late: false alarms in clean dynamic flight and survival of an AR-DoS, fused at
  // the delayed horizon (AidingParams::fixDelayS) and, for reference, on arrival
  num("faults_late_fixes_false_alarms", lateAlarms);
  num("faults_late_fixes_magnetometer_false_alarms", lateMagAlarms);
  num("faults_late_fixes_min_survived", lateMinSurvived);
  num("faults_late_fixes_worst_alarm_delay_s", lateWorstDelay);
  num("faults_late_fixes_missed_alarms", lateMissed);
  num("faults_late_fixes_on_arrival_false_alarms", arrivalAlarms);
  num("faults_late_fixes_on_arrival_min_survived", arrivalMinSurvived);
  // GNSS-grade fixes with MARS at its motion-capture sigmas (AidingParams::maxFixNoiseScale):
  // false alarms in clean flight, AR-DoS alarmed and survived; 0.3 m/s of velocity noise apart
  num("faults_gnss_false_alarms", gnssAlarms);
  num("faults_gnss_missed_alarms", gnssMissed);
  num("faults_gnss_worst_alarm_delay_s", gnssWorstDelay);
  num("faults_gnss_min_survived", gnssMinSurvived);
  num("faults_gnss_velocity_false_alarms", gnssVelocityAlarms);
}

}  // namespace campaign
