# mars-identify (Ceres) lands here (issue: identify).
