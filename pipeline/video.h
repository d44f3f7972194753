// MP4 output through the ffmpeg executable (Debian's ffmpeg package): H.264 (libx264, yuv420p) where
// the build has it, MPEG-4 Part 2 otherwise. The file appears atomically when complete: a failure
// (a full disk, ffmpeg ending) or a stop leaves the file that was there before, and no temporary.
#ifndef PIPELINE_VIDEO_H_
#define PIPELINE_VIDEO_H_

#include <memory>
#include <string>

#include "datasets/image.h"
#include "util/child_process.h"

namespace nerf {

class VideoWriter {
 public:
  // Starts ffmpeg writing `path` (frames of width x height, even sizes are padded by ffmpeg).
  VideoWriter(const std::string& path, int width, int height, int fps = 30);
  ~VideoWriter();
  void AddFrame(const Image& rgb);
  // Waits for ffmpeg and renames the temporary file to `path`; throws InputError with ffmpeg's
  // reason if it failed, Interrupted on a stop.
  void Finish();
  const std::string& codec() const { return codec_; }

 private:
  [[noreturn]] void Fail(const std::string& what);
  void RemoveTemporaries();
  std::string path_, temp_path_, log_path_, codec_;
  int width_, height_, frames_ = 0;
  std::unique_ptr<ChildProcess> ffmpeg_;
};

// The frames (packets) of the first video stream of `path`, counted by ffprobe; 0 if unreadable.
int CountVideoFrames(const std::string& path);

// "libx264" if this ffmpeg can encode H.264, else "mpeg4"; throws InputError if ffmpeg is missing.
std::string ChooseVideoCodec();

// Disparity -> RGB with the turbo colour map, normalised by [lo, hi].
Image ColourMapDisparity(const float* disparity, int width, int height, float lo, float hi);

}  // namespace nerf

#endif  // PIPELINE_VIDEO_H_
