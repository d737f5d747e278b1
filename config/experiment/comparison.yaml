# The comparison of the paper job, declared before any run: what counts as a practically
# relevant effect per metric, the tests, the level and the correction. The analysis
# (auv_control.analysis.comparison, auv_sim.experiment.paper_mc) reads every number from here and
# the report prints this file's content; docs/statistics.md defines the five verdicts.
# Every entry carries a one-line reason.

alpha:
  value: 0.05
  reason: "the conventional level of a confirmatory test; the margins, not alpha, decide what is large enough to matter"

correction:
  method: holm
  family: "the claims of one claims table (one Monte Carlo): the difference tests form one family, the equivalence tests another"
  reason: "Holm controls the family-wise error over the claims without assuming independence and is uniformly more powerful than Bonferroni"

tests:
  difference:
    method: wilcoxon_signed_rank
    reason: "paired seeds (same plant draw, noise and disturbances for both laws); the metrics are skewed, so a rank test of the paired differences, two-sided"
  equivalence:
    method: tost_wilcoxon
    reason: "two one-sided Wilcoxon signed-rank tests of d + margin (greater) and d - margin (less), scipy; the same rank test as the difference test, no normality assumed"
  effect:
    method: hodges_lehmann
    confidence: 0.95
    reason: "the estimate that goes with the signed-rank test, with its distribution-free interval"
  beyond_margin:
    rule: ci
    reason: "an effect reads as beyond the margin only when its whole 95 % interval lies beyond it, so a large point estimate with a wide interval is not called reproduced"
  share:
    method: binomial
    reason: "a yes/no criterion per seed (a gain settles, keeps growing, rises and falls after a push): exact two-sided binomial test of the share of seeds against share_threshold"

# Where the paper's metrics are computed: its controller measures depth with a pressure
# sensor and yaw with an IMU, and no truth is available in a pool, so its tracking error is
# the reference minus what the controller sees. The claims use the same signal.
signal:
  error: estimate
  reason: "the paper's RMSE can only be on the measured (controller's) pose; the true-pose value is shown beside it"

# Margin of practical relevance per claimed metric. kind: absolute (in unit) or relative (a
# share of AGSTA's median over the seeds of the claim, applied as an absolute margin).
margins:
  int_z:
    kind: relative
    value: 0.10
    reason: "a 10 % change of the summed depth thrust is the smallest energy saving worth a controller change"
  int_psi:
    kind: relative
    value: 0.10
    reason: "as for depth: 10 % of the summed yaw torque"
  rmse_z:
    kind: absolute
    value: 0.002
    unit: m
    reason: "the depth resolution of the MS5837-30BA pressure sensor: 0.2 mbar at OSR 8192 (its datasheet), 2 mm of water"
  rmse_psi:
    kind: absolute
    value: 0.5
    unit: deg
    reason: "the heading resolution and noise of a small MEMS AHRS, about 0.5 deg (assumption: Leonard's AHRS is not named in the paper)"

gains:
  settled_drift:
    value: 0.05
    reason: "IAGSTA's sign-switching law wanders in a band and never stops: settled means the line fitted to k1 over the last 20 % of the run rises by less than 5 % of max k1 in absolute value, on both axes"
  growing_drift:
    value: 0.01
    reason: "AGSTA's law is monotone: growing means that line rises by more than 1 % of max k1, on both axes"
  push:
    rise: 0.05
    peak_within: 5.0
    after: 10.0
    reason: "Fig. 10: after a push IAGSTA's depth k1 rises (by more than 0.05 within 5 s) and falls back (0.05 below that peak 10 s after the push); a push within 10 s of the end is not judged"
  share_threshold:
    value: 0.5
    reason: "the paper shows one run per law (Figs 3, 4, 7, 10); a behaviour is the law's when it holds on a majority of seeds"
