// Frames of a video as photos for the pose pipeline: the video is split into `target_frames`
// windows of consecutive frames, evenly over its length, and the sharpest frame of each window
// (highest variance of the Laplacian of its grey image, at most 640 px wide) is kept: a walk
// around an object filmed with a phone has motion blur that varies from frame to frame, and
// COLMAP finds far fewer features in a blurred frame. Then two kinds of kept frames are dropped,
// with a count: a window's best that is still blurred (the camera shook through the whole window),
// and a frame that repeats the one kept before it (the camera stood still), which adds no view and
// only weights that spot in training.
#ifndef SFM_VIDEO_FRAMES_H_
#define SFM_VIDEO_FRAMES_H_

#include <string>
#include <vector>

namespace nerf {

struct VideoFrameOptions {
  int target_frames = 150;  // frames kept (fewer when the video has fewer)
  int min_frames = 10;      // a video with fewer decodable frames, or fewer kept ones, is refused
  // A window's sharpest frame below this fraction of the median window's sharpness is blurred.
  double blurred_fraction = 0.25;
  // A frame whose 64-pixel-wide grey thumbnail differs from the last kept one's by less than this
  // mean absolute difference (of [0, 1] values) repeats it. A thumbnail pixel averages hundreds of
  // the frame's, so a still shot's sensor noise and compression stay near 0.0003 (H.264 repeats of
  // one frame: 0.00001), while the slowest synthetic walk in the tests moves 0.003 per window.
  double duplicate_difference = 0.001;
  void Check() const;       // throws InputError
};

struct ExtractedFrames {
  std::vector<std::string> paths;  // in capture order; file names sort in the same order
  int decoded_frames = 0;
  int listed_frames = 0;  // the container's frame count; more than decoded for a cut-short file
  int dropped_blurred = 0;     // windows whose best frame was blurred
  int dropped_duplicates = 0;  // windows whose best frame repeated the one kept before
  double fps = 0;
  double seconds = 0;  // spent extracting
};

// True for the file extensions read as videos (.mp4 .mov .m4v .avi .mkv .webm, any case).
bool HasVideoExtension(const std::string& path);

// Writes the kept frames as OUT_DIR/frame_00000.jpg, ... (JPEG quality 95), replacing what was
// there. Holds two frames at a time, whatever the video's length. Throws InputError naming the
// video when it cannot be opened or decoded, or is too short; Interrupted (OUT_DIR removed) on a stop.
ExtractedFrames ExtractVideoFrames(const std::string& video_path, const std::string& out_dir,
                                   const VideoFrameOptions& options);

}  // namespace nerf

#endif  // SFM_VIDEO_FRAMES_H_
