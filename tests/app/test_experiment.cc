// The experiment's choices that do not need a robot: the selection of the optimized policy among
// the tested actors (app/experiment.h better_test), folded over scoring sequences the way the
// learning stage folds its test episodes.
#include <gtest/gtest.h>

#include <vector>

#include "app/experiment.h"

using namespace bipedlab;

namespace {
TestRecord test(int episode, double score, bool fell) {
  TestRecord t;
  t.episode = episode;
  t.score = score;
  t.fell = fell;
  return t;
}

// the learning stage's fold: the first test is the best until a better one comes
int selected(const std::vector<TestRecord>& tests) {
  bool have = false;
  TestRecord best;
  for (const TestRecord& t : tests)
    if (!have || better_test(t, best)) {
      best = t;
      have = true;
    }
  return have ? best.episode : -1;
}
}  // namespace

TEST(ExperimentSelection, PicksTheBestScoringTestedActor) {
  EXPECT_EQ(selected({test(0, 0.5, false), test(2, 0.3, false), test(4, 0.7, false),
                      test(6, 0.6, false)}),
            4);
  // a later actor that only ties the fresh one does not replace it
  EXPECT_EQ(selected({test(0, 0.5, false), test(2, 0.5, false)}), 0);
  // nothing better than the fresh actor: the fresh actor
  EXPECT_EQ(selected({test(0, 0.5, false), test(2, 0.1, false), test(4, -3.0, false)}), 0);
}

TEST(ExperimentSelection, NeverPrefersAnActorThatFellOverOneThatDidNot) {
  // a dive: the highest score (fast, then the fall), still not selected
  EXPECT_EQ(selected({test(0, 0.5, false), test(2, 1e6, true), test(4, 0.4, false)}), 0);
  EXPECT_EQ(selected({test(0, 1e6, true), test(2, -1e6, false)}), 2);
  // among falls only, the best score
  EXPECT_EQ(selected({test(0, -5.0, true), test(2, -1.0, true), test(4, -2.0, true)}), 2);
  // a fall after walks that did not fall never wins, whatever its order
  for (int k = 0; k < 4; ++k) {
    std::vector<TestRecord> ts;
    for (int i = 0; i < 4; ++i) ts.push_back(test(2 * i, i == k ? 1e9 : 0.1 * i, i == k));
    const int s = selected(ts);
    EXPECT_NE(s, 2 * k) << "the fall at " << k << " was selected";
    EXPECT_EQ(s, k == 3 ? 4 : 6);
  }
}
