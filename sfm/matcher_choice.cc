#include "sfm/matcher_choice.h"

#include <algorithm>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "util/error.h"
#include "util/median.h"

namespace nerf {
namespace {

std::string FixedDecimals(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", decimals, value);
  return text;
}

// A 32 x 24 grey thumbnail with zero mean and unit norm (so distances compare structure, not
// exposure). JPEG decoding at 1/8 scale keeps this fast for full-size photos.
cv::Mat Thumbnail(const std::string& path) {
  cv::Mat image = cv::imread(path, cv::IMREAD_REDUCED_GRAYSCALE_8);
  if (image.empty()) image = cv::imread(path, cv::IMREAD_GRAYSCALE);
  CheckInput(!image.empty(), path, "cannot read image");
  cv::Mat small;
  cv::resize(image, small, cv::Size(32, 24), 0, 0, cv::INTER_AREA);
  small.convertTo(small, CV_32F);
  small -= cv::mean(small)[0];
  const double norm = cv::norm(small);
  if (norm > 0) small /= norm;
  return small;
}

}  // namespace

void MatcherChoiceOptions::Check() const {
  if (requested != "auto" && requested != "exhaustive" && requested != "sequential" && requested != "vocab_tree") {
    throw InputError(StrCat("matcher: expected auto, exhaustive, sequential or vocab_tree, got '", requested, "'"));
  }
  if (max_exhaustive < 2) throw InputError("max_exhaustive must be >= 2");
  if (!(max_ordered_score > 0 && max_ordered_score < 1)) throw InputError("max_ordered_score must be in (0, 1)");
}

double CaptureOrderScore(const std::vector<std::string>& photos) {
  CheckInput(photos.size() >= 4, "photos", "need at least 4 photos to judge their order");
  std::vector<cv::Mat> thumbnails(photos.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(photos.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) thumbnails[i] = Thumbnail(photos[i]);
  });
  const size_t n = photos.size();
  std::vector<double> consecutive, distant;
  for (size_t i = 0; i + 1 < n; ++i) consecutive.push_back(cv::norm(thumbnails[i] - thumbnails[i + 1]));
  for (size_t i = 0; i < n; ++i) distant.push_back(cv::norm(thumbnails[i] - thumbnails[(i + n / 2) % n]));
  const double far = UpperMedian(distant);
  return far > 0 ? UpperMedian(consecutive) / far : 1.0;
}

MatcherChoice ChooseMatcher(const std::vector<std::string>& photos, bool known_order,
                            const MatcherChoiceOptions& options) {
  options.Check();
  MatcherChoice choice;
  const size_t n = photos.size();
  if (options.requested != "auto") {
    choice.matcher = options.requested;
    choice.reason = "set by option";
    choice.capture_order = known_order;
    return choice;
  }
  if (static_cast<int>(n) <= options.max_exhaustive) {
    choice.capture_order = known_order;
    choice.matcher = "exhaustive";
    choice.reason = StrCat(n, " photos (<= ", options.max_exhaustive, "): every pair is matched");
    return choice;
  }
  if (known_order) {
    choice.capture_order = true;
    choice.matcher = "sequential";
    choice.reason = StrCat(n, " frames of a video, in capture order: each with its successors, plus loop detection");
    return choice;
  }
  choice.order_score = CaptureOrderScore(photos);
  if (choice.order_score <= options.max_ordered_score) {
    choice.capture_order = true;
    choice.matcher = "sequential";
    choice.reason = StrCat(n, " photos in capture order (consecutive photos ", FixedDecimals(1.0 / choice.order_score, 2),
                           "x more alike than distant ones): each with its successors, plus loop detection");
  } else {
    choice.matcher = "vocab_tree";
    // The score is the consecutive photos' difference over distant ones': capture order needs them
    // at least 1 / max_ordered_score times more alike.
    choice.reason = StrCat(n, " photos in no capture order (consecutive photos ",
                           choice.order_score < 1 ? StrCat("only ", FixedDecimals(1.0 / choice.order_score, 2), "x")
                                                  : std::string("no"),
                           " more alike than distant ones, under the ", FixedDecimals(1.0 / options.max_ordered_score, 2),
                           "x of capture order; score ", FixedDecimals(choice.order_score, 2),
                           "): each with its most similar photos by vocabulary tree");
  }
  return choice;
}

}  // namespace nerf
