// A float image in memory and its file IO through OpenImageIO.
//
// Pixels are interleaved, row-major, top row first, values in [0, 1]. RGBA files keep 4 channels with
// straight (unassociated) alpha, as Blender's PNGs store them; everything else is read as RGB.
#ifndef DATASETS_IMAGE_H_
#define DATASETS_IMAGE_H_

#include <functional>
#include <string>
#include <vector>

namespace nerf {

struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;  // 3 (RGB) or 4 (RGBA)
  std::vector<float> pixels;

  Image() = default;
  Image(int width, int height, int channels)
      : width(width), height(height), channels(channels),
        pixels(static_cast<size_t>(width) * height * channels, 0.0f) {}
  float& at(int x, int y, int c) { return pixels[(static_cast<size_t>(y) * width + x) * channels + c]; }
  float at(int x, int y, int c) const {
    return pixels[(static_cast<size_t>(y) * width + x) * channels + c];
  }
};

struct ImageSize {
  int width = 0;
  int height = 0;
  int channels = 0;
  int orientation = 1;  // EXIF orientation of the file (1: stored upright)
};

// True for file names that the loaders treat as images (.jpg .jpeg .png .tif .tiff .exr, any case).
bool HasImageExtension(const std::string& path);

// Reads an image, applying its EXIF orientation. Throws InputError naming the file if it is missing or
// cannot be decoded.
Image ReadImage(const std::string& path);
// ReadImage on each path, one thread per core (decoding 100 800x800 PNGs takes seconds), then
// `transform` (if given) on each image in the same thread. The first failing path's error (in path
// order) is rethrown.
std::vector<Image> ReadImages(const std::vector<std::string>& paths,
                              const std::function<Image(Image)>& transform = nullptr);
// Size after EXIF orientation, from the header only (no pixel decoding).
ImageSize ReadImageSize(const std::string& path);

// Writes 8-bit (PNG/JPEG) atomically; the format follows the extension.
void WriteImage(const std::string& path, const Image& image);
// Writes 32-bit floats as they are, unclamped (EXR, TIFF), atomically, with no time stamp.
void WriteImageFloat(const std::string& path, const Image& image);

// Area-averaged downscale of an image file so that it becomes out_width x out_height, keeping its
// metadata (EXIF focal length and camera model) and applying its orientation. Used to build the
// embedded scenes and LLFF's images_N folders.
void ResizeImageFile(const std::string& input_path, const std::string& output_path, int out_width,
                     int out_height);

struct ResizeTarget {
  std::string path;
  int width = 0;
  int height = 0;
};
// As ResizeImageFile for several sizes, decoding the input once.
void ResizeImageFileTo(const std::string& input_path, const std::vector<ResizeTarget>& targets);

}  // namespace nerf

#endif  // DATASETS_IMAGE_H_
