// Writes CMYK JPEGs for tests, as Photoshop stores them (and as the Adobe marker that libjpeg
// writes announces): each ink inverted, 255 meaning none. No command-line tool here makes one.
#ifndef DATASETS_CMYK_JPEG_TEST_UTIL_H_
#define DATASETS_CMYK_JPEG_TEST_UTIL_H_

#include <jpeglib.h>

#include <cstdio>
#include <string>
#include <vector>

namespace nerf {

// `inks`: width * height * 4 bytes, C M Y K per pixel, inverted. False if the file cannot be written.
inline bool WriteCmykJpeg(const std::string& path, int width, int height, const std::vector<unsigned char>& inks) {
  FILE* file = std::fopen(path.c_str(), "wb");
  if (!file) return false;
  jpeg_compress_struct compress;
  jpeg_error_mgr errors;
  compress.err = jpeg_std_error(&errors);
  jpeg_create_compress(&compress);
  jpeg_stdio_dest(&compress, file);
  compress.image_width = width;
  compress.image_height = height;
  compress.input_components = 4;
  compress.in_color_space = JCS_CMYK;
  jpeg_set_defaults(&compress);
  jpeg_set_quality(&compress, 95, TRUE);
  jpeg_start_compress(&compress, TRUE);
  for (int y = 0; y < height; ++y) {
    JSAMPROW row = const_cast<unsigned char*>(&inks[static_cast<size_t>(y) * width * 4]);
    jpeg_write_scanlines(&compress, &row, 1);
  }
  jpeg_finish_compress(&compress);
  jpeg_destroy_compress(&compress);
  return std::fclose(file) == 0;
}

}  // namespace nerf

#endif  // DATASETS_CMYK_JPEG_TEST_UTIL_H_
