#pragma once
// The steady-state stop rule (scene field numerics.stop, docs/numerics.md "Stopping at a
// steady state"): decides, window by window, when a damper's excitation may end because
// its answer has stopped moving.
#include <vector>

#include "scene.hpp"

namespace granudamp {

class SteadyStop {
 public:
  // `duration_s`: the excitation's full length, the horizon the trend is carried to.
  SteadyStop(const StopRule& rule, double duration_s) : rule_(rule), duration_s_(duration_s) {}

  // Takes the level (dB) of the window of rule.window_cycles cycles that ended at `t_s`
  // (time since the excitation began) and answers whether the run may stop there: at
  // least min_duration_s run, the last three windows within tolerance_dB of each other,
  // and the trend (the least-squares slope over the windows of the second half of the
  // time so far) times the time left to duration_s below tolerance_dB. The level is 20 log10 of the link amplitude (its change
  // is the damping effect's, sign turned) or, on the prescribed rig, of the force.
  bool add_window(double t_s, double level_dB);

  // The projected change of the last call (dB): slope times the time left; 0 before three
  // windows.
  double projected_change_dB() const { return projected_change_dB_; }

  // The windows so far, for a checkpoint (engine/checkpoint.hpp): a rule restored from
  // them answers the next windows as the one they came from.
  struct State {
    std::vector<double> t_s, level_dB;
    double projected_change_dB = 0;
  };
  State state() const { return {t_s_, level_dB_, projected_change_dB_}; }
  void restore(State s) {
    t_s_ = std::move(s.t_s);
    level_dB_ = std::move(s.level_dB);
    projected_change_dB_ = s.projected_change_dB;
  }

 private:
  StopRule rule_;
  double duration_s_;
  std::vector<double> t_s_, level_dB_;
  double projected_change_dB_ = 0;
};

}  // namespace granudamp
