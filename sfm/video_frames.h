// Frames of a video as photos for the pose pipeline: the video is split into `target_frames`
// windows of consecutive frames, evenly over its length, and the sharpest frame of each window
// (highest variance of the Laplacian of its grey image, at most 640 px wide) is kept: a walk
// around an object filmed with a phone has motion blur that varies from frame to frame, and
// COLMAP finds far fewer features in a blurred frame.
#ifndef SFM_VIDEO_FRAMES_H_
#define SFM_VIDEO_FRAMES_H_

#include <string>
#include <vector>

namespace nerf {

struct VideoFrameOptions {
  int target_frames = 150;  // frames kept (fewer when the video has fewer)
  int min_frames = 10;      // a video with fewer decodable frames is refused
  void Check() const;       // throws InputError
};

struct ExtractedFrames {
  std::vector<std::string> paths;  // in capture order; file names sort in the same order
  int decoded_frames = 0;
  int listed_frames = 0;  // the container's frame count; more than decoded for a cut-short file
  double fps = 0;
  double seconds = 0;  // spent extracting
};

// True for the file extensions read as videos (.mp4 .mov .m4v .avi .mkv .webm, any case).
bool HasVideoExtension(const std::string& path);

// Writes the kept frames as OUT_DIR/frame_00000.jpg, ... (JPEG quality 95), replacing what was
// there. Throws InputError naming the video when it cannot be opened or decoded, or is too short.
ExtractedFrames ExtractVideoFrames(const std::string& video_path, const std::string& out_dir,
                                   const VideoFrameOptions& options);

}  // namespace nerf

#endif  // SFM_VIDEO_FRAMES_H_
