// Which COLMAP matcher a set of photos gets, from their count and their order:
//   at most max_exhaustive photos: exhaustive matching (every pair; its cost grows with the square
//     of the count);
//   more, in capture order (frames of a video, or files whose consecutive photos look far more
//     alike than random pairs): sequential matching with loop detection;
//   more, in no order: vocabulary-tree retrieval, each photo matched with its most similar ones.
// Both of the latter use a vocabulary tree built from the scene's own features (nothing to
// download). The order is judged from tiny grey thumbnails: the median distance between
// consecutive photos against the median distance between photos far apart in the list.
#ifndef SFM_MATCHER_CHOICE_H_
#define SFM_MATCHER_CHOICE_H_

#include <string>
#include <vector>

namespace nerf {

struct MatcherChoice {
  std::string matcher;   // exhaustive | sequential | vocab_tree
  std::string reason;
  double order_score = -1;  // consecutive / distant thumbnail distance; < 0: not measured
  bool capture_order = false;  // the photos are a video's frames or measured to be in capture order
};

struct MatcherChoiceOptions {
  std::string requested = "auto";  // auto | exhaustive | sequential | vocab_tree
  int max_exhaustive = 40;         // photos
  double max_ordered_score = 0.6;  // consecutive photos at most this alike (relative) count as ordered
  void Check() const;              // throws InputError
};

// `photos` in the order COLMAP will see them (sorted names); known_order: they are a video's frames.
MatcherChoice ChooseMatcher(const std::vector<std::string>& photos, bool known_order,
                            const MatcherChoiceOptions& options);

// The median thumbnail distance of consecutive photos over that of photos half the list apart
// (near 1 for a shuffled folder, far below 1 for a walk around the subject in file order).
double CaptureOrderScore(const std::vector<std::string>& photos);

}  // namespace nerf

#endif  // SFM_MATCHER_CHOICE_H_
