// A render's frames as files, so that a render farm can render a path in shards and one process can
// encode them: OUT/frames/rgb_00000.png (8-bit RGB) and OUT/frames/disparity_00000.tif (32-bit float
// disparity, as rendered), numbered by the frame's index on the path.
//
// A whole render and an assembly of shards encode the same bytes: the colours are rounded to 8 bits
// once (QuantizedRgb) before they are written or encoded, and the disparity video's colour range
// (1st to 99th percentile over all frames) is taken from the same floats.
#ifndef PIPELINE_FRAME_FILES_H_
#define PIPELINE_FRAME_FILES_H_

#include <string>
#include <vector>

#include "datasets/image.h"
#include "nerf/core/rendered_image.h"

namespace nerf {

std::string RgbFrameName(int index);        // rgb_00007.png
std::string DisparityFrameName(int index);  // disparity_00007.tif

// Colours rounded to the 8-bit levels a PNG and the video keep (each value k / 255).
Image QuantizedRgb(const Image& rgb);

// Writes both files of frame `index` into `dir` (atomically, each).
void WriteFrameFiles(const std::string& dir, int index, const Image& quantized_rgb,
                     const std::vector<float>& disparity);

// The frames in `dir`: indices 0..N-1, each with both files, all of one size. Throws InputError
// naming the folder and the first missing file (a gap), or a frame of another size.
int CountFrameFiles(const std::string& dir);
Image ReadRgbFrame(const std::string& dir, int index);
std::vector<float> ReadDisparityFrame(const std::string& dir, int index, int width, int height);

// The disparity video from every frame's disparity, its colour range their 1st to 99th percentile.
void WriteDisparityVideo(const std::string& path, const std::vector<std::vector<float>>& disparities, int width,
                         int height, int fps);

}  // namespace nerf

#endif  // PIPELINE_FRAME_FILES_H_
