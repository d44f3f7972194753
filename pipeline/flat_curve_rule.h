// When a run stops paying: training ends before its budget once the held-out estimate has stopped
// rising.
//
// The rule, over the held-out estimates of the run (pipeline/heldout_eval.h, every
// eval_every_seconds): after an estimate at time t, the best estimate of the window (t - W, t] is
// compared with the best before it; if it is under `min_gain_db` above that, the curve is flat and
// training ends. W is `window_minutes`; an estimate needs at least one before the window, so
// nothing ends in the first W minutes of the curve. A field that starts over (camera refinement's
// restart) makes the earlier estimates meaningless for the new field, so the rule forgets them.
//
// The budget stays the cap: the rule only ends training earlier.
#ifndef PIPELINE_FLAT_CURVE_RULE_H_
#define PIPELINE_FLAT_CURVE_RULE_H_

#include <string>
#include <vector>

namespace nerf {

class FlatCurveRule {
 public:
  // window_minutes 0: the rule is off (Add never says flat).
  FlatCurveRule(double window_minutes, double min_gain_db);

  // Adds the estimate `psnr` (dB) at `seconds` into the run; true when the curve is now flat.
  bool Add(double seconds, double psnr);
  // Forgets the estimates so far (the field started over at `seconds`).
  void Restart();
  // Why it said flat, for the output and the report: "the held-out estimate gained +0.02 dB in the
  // last 2 minutes (best 27.41 dB against 27.39 before them; under 0.05 dB: stop_when_flat_minutes
  // 2, stop_when_flat_db 0.05)".
  std::string Reason() const { return reason_; }

 private:
  struct Point {
    double seconds, psnr;
  };
  double window_seconds_, min_gain_db_;
  std::vector<Point> points_;
  std::string reason_;
};

}  // namespace nerf

#endif  // PIPELINE_FLAT_CURVE_RULE_H_
