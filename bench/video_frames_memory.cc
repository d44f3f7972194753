// Frames from a video as `nerf poses VIDEO` extracts them, with the time and the process's peak
// memory: the extraction holds two frames at a time, so a long 4K clip peaks where a short one does.
//   build/bench/video_frames_memory CLIP.mp4 OUT_DIR
#include <sys/resource.h>

#include <cstdio>

#include "sfm/video_frames.h"
#include "util/error.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: video_frames_memory VIDEO OUT_DIR\n");
    return 2;
  }
  try {
    const nerf::ExtractedFrames frames = nerf::ExtractVideoFrames(argv[1], argv[2], nerf::VideoFrameOptions{});
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    std::printf("%s: %d frames decoded (%d listed), %zu kept, %d repeated and %d blurred dropped, %.1f s, peak %.0f MiB\n",
                argv[1], frames.decoded_frames, frames.listed_frames, frames.paths.size(), frames.dropped_duplicates,
                frames.dropped_blurred, frames.seconds, usage.ru_maxrss / 1024.0);
  } catch (const nerf::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
