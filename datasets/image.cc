#include "datasets/image.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <atomic>
#include <cctype>
#include <cmath>
#include <exception>
#include <filesystem>
#include <memory>
#include <mutex>
#include <thread>

#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

namespace {

// OpenImageIO 2.4.7 (Debian's package) can crash when two threads open JPEGs at once: reading the
// header decodes the ICC profile, which is not thread-safe there (OpenImageIO issue #3756; phone
// photos carry such profiles, and the embedded fern's loader test crashed once). So images are
// opened, which reads the header, one at a time; their pixels are decoded in parallel.
std::unique_ptr<OIIO::ImageInput> OpenImage(const std::string& path) {
  static std::mutex open_mutex;
  std::lock_guard<std::mutex> lock(open_mutex);
  auto input = OIIO::ImageInput::open(path);
  if (!input) throw InputError(StrCat(path, ": cannot read image (", OIIO::geterror(), ")"));
  return input;
}

OIIO::ImageBuf ReadOriented(const std::string& path) {
  CheckInput(fs::exists(path), path, "image file not found");
  const std::unique_ptr<OIIO::ImageInput> input = OpenImage(path);
  OIIO::ImageSpec spec = input->spec();
  spec.set_format(OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf source(spec);
  if (!input->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, source.localpixels())) {
    throw InputError(StrCat(path, ": cannot read image (", input->geterror(), ")"));
  }
  // EXIF orientation (phones often store portrait shots rotated).
  if (source.orientation() != 1) return OIIO::ImageBufAlgo::reorient(source);
  return source;
}

}  // namespace

bool HasImageExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".tif" || ext == ".tiff" ||
         ext == ".exr";
}

Image ReadImage(const std::string& path) {
  const OIIO::ImageBuf buf = ReadOriented(path);
  const OIIO::ImageSpec& spec = buf.spec();
  CheckInput(spec.nchannels >= 1, path, "image has no channels");
  // Grey -> RGB, RGB stays, RGBA stays; extra channels beyond 4 are dropped.
  const int channels = spec.nchannels >= 4 ? 4 : 3;
  Image image(spec.width, spec.height, channels);
  std::vector<float> raw(static_cast<size_t>(spec.width) * spec.height * spec.nchannels);
  if (!buf.get_pixels(buf.roi(), OIIO::TypeDesc::FLOAT, raw.data())) {
    throw InputError(StrCat(path, ": cannot decode pixels (", buf.geterror(), ")"));
  }
  const bool associated = spec.nchannels >= 4 && spec.alpha_channel == 3 &&
                          spec.get_int_attribute("oiio:UnassociatedAlpha", 0) == 0;
  const size_t n = static_cast<size_t>(spec.width) * spec.height;
  for (size_t i = 0; i < n; ++i) {
    const float* src = &raw[i * spec.nchannels];
    for (int c = 0; c < std::min(spec.nchannels, 4); ++c) {
      // Floating-point formats (.exr, .tif) can hold NaN and infinities; no colour means them.
      CheckInput(std::isfinite(src[c]), path, "pixel (", i % spec.width, ", ", i / spec.width, ") channel ", c,
                 " is not a finite number (", src[c], ")");
    }
    float* dst = &image.pixels[i * channels];
    for (int c = 0; c < 3; ++c) dst[c] = src[spec.nchannels >= 3 ? c : 0];
    if (channels == 4) {
      const float alpha = src[3];
      dst[3] = alpha;
      // OpenImageIO hands PNG RGBA over premultiplied; undo it to get Blender's straight colour.
      if (associated && alpha > 0.0f) {
        for (int c = 0; c < 3; ++c) dst[c] = std::min(1.0f, dst[c] / alpha);
      }
    }
    for (int c = 0; c < channels; ++c) dst[c] = std::clamp(dst[c], 0.0f, 1.0f);
  }
  return image;
}

std::vector<Image> ReadImages(const std::vector<std::string>& paths,
                              const std::function<Image(Image)>& transform) {
  std::vector<Image> images(paths.size());
  std::vector<std::exception_ptr> errors(paths.size());
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t i = next++; i < paths.size(); i = next++) {
      try {
        images[i] = ReadImage(paths[i]);
        if (transform) images[i] = transform(std::move(images[i]));
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  const size_t n_threads =
      std::clamp<size_t>(std::thread::hardware_concurrency(), 1, std::max<size_t>(1, paths.size()));
  std::vector<std::thread> threads;
  for (size_t t = 1; t < n_threads; ++t) threads.emplace_back(work);
  work();
  for (std::thread& thread : threads) thread.join();
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }
  return images;
}

ImageSize ReadImageSize(const std::string& path) {
  CheckInput(fs::exists(path), path, "image file not found");
  const std::unique_ptr<OIIO::ImageInput> input = OpenImage(path);
  const OIIO::ImageSpec& spec = input->spec();
  const int orientation = spec.get_int_attribute("Orientation", 1);
  ImageSize size{spec.width, spec.height, spec.nchannels >= 4 ? 4 : 3, orientation};
  if (orientation >= 5 && orientation <= 8) std::swap(size.width, size.height);  // 90-degree turns
  return size;
}

namespace {

// Why an OpenImageIO write failed: the writer's own message, else the global one, else errno's.
std::string WriteFailure(const OIIO::ImageOutput* out) {
  const int errno_now = errno;
  std::string reason = out ? out->geterror() : "";
  if (reason.empty()) reason = OIIO::geterror();
  if (reason.empty() && errno_now != 0) reason = std::strerror(errno_now);
  return reason.empty() ? "unknown reason" : reason;
}

}  // namespace

void WriteImage(const std::string& path, const Image& image) {
  OIIO::ImageSpec spec(image.width, image.height, image.channels, OIIO::TypeDesc::UINT8);
  if (image.channels == 4) {
    spec.alpha_channel = 3;
    spec.attribute("oiio:UnassociatedAlpha", 1);
  }
  spec.attribute("CompressionQuality", 95);
  WriteFileAtomically(path, [&](const std::string& temp_path) {
    auto out = OIIO::ImageOutput::create(path);
    errno = 0;
    if (!out || !out->open(temp_path, spec) ||
        !out->write_image(OIIO::TypeDesc::FLOAT, image.pixels.data()) || !out->close()) {
      throw InputError(StrCat(path, ": cannot write image (", WriteFailure(out.get()), ")"));
    }
  });
}

void WriteImageFloat(const std::string& path, const Image& image) {
  OIIO::ImageSpec spec(image.width, image.height, image.channels, OIIO::TypeDesc::FLOAT);
  spec.attribute("DateTime", "");  // no time stamp: the same pixels give the same file
  WriteFileAtomically(path, [&](const std::string& temp_path) {
    auto out = OIIO::ImageOutput::create(path);
    errno = 0;
    if (!out || !out->open(temp_path, spec) || !out->write_image(OIIO::TypeDesc::FLOAT, image.pixels.data()) ||
        !out->close()) {
      throw InputError(StrCat(path, ": cannot write image (", WriteFailure(out.get()), ")"));
    }
  });
}

namespace {

void WriteResized(const OIIO::ImageBuf& source, const std::string& input_path, const ResizeTarget& target) {
  OIIO::ImageSpec spec = source.spec();
  spec.width = spec.full_width = target.width;
  spec.height = spec.full_height = target.height;
  spec.attribute("Orientation", 1);  // pixels are upright now
  OIIO::ImageBuf resized(spec);
  // A box filter as wide as the scale factor averages the covered source area.
  const float filter_width = std::max(1.0f, static_cast<float>(source.spec().width) / target.width);
  if (!OIIO::ImageBufAlgo::resize(resized, source, "box", filter_width)) {
    throw InputError(StrCat(input_path, ": resize failed (", resized.geterror(), ")"));
  }
  resized.specmod().attribute("CompressionQuality", 92);
  WriteFileAtomically(target.path, [&](const std::string& temp_path) {
    if (!resized.write(temp_path, OIIO::TypeDesc::UINT8)) {
      throw InputError(StrCat(target.path, ": cannot write image (", resized.geterror(), ")"));
    }
  });
}

}  // namespace

void ResizeImageFile(const std::string& input_path, const std::string& output_path, int out_width,
                     int out_height) {
  ResizeImageFileTo(input_path, {{output_path, out_width, out_height}});
}

void ResizeImageFileTo(const std::string& input_path, const std::vector<ResizeTarget>& targets) {
  const OIIO::ImageBuf source = ReadOriented(input_path);
  for (const ResizeTarget& target : targets) WriteResized(source, input_path, target);
}

}  // namespace nerf
