// JPEG through libjpeg(-turbo): light enough to link everywhere (OpenCV's imgcodecs costs a
// quarter second of start-up per process). Warnings (premature end of data, corrupt
// segments) are errors here: a truncated JPEG must not decode to a silently grey image.
#include <cstdio>
#include <csetjmp>
#include <cstring>
#include <fstream>

#include <jpeglib.h>

#include "data/kitti_io.hpp"
#include "engine/error.hpp"

namespace epc::data {
namespace {

struct ErrorMgr {
  jpeg_error_mgr pub;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = {0};
  bool plain = false;  // the message says all (a limit, an unsupported coding), not "corrupt"
};

// Limits on what a header may declare, checked before anything is allocated for the pixels.
constexpr unsigned kMaxSide = 1u << 15;          // as for PNG
constexpr uint64_t kMaxBytes = uint64_t(1) << 31;  // decoded RGB
// A Huffman-coded JPEG spends at least one bit on each 8x8 block of the component its first
// scan codes, and no component has fewer blocks than pixels / (64 * 16) (sampling factors are
// 1..4 each way): so a file of N bytes decodes to at most 8192 N pixels. (Arithmetic coding has
// no such bound and is refused: a file's size must bound what it decodes to.)
constexpr uint64_t kMaxPixelsPerByte = 8 * 64 * 16;

void on_error_exit(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<ErrorMgr*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, err->message);
  std::longjmp(err->jump, 1);
}

void on_emit_message(j_common_ptr cinfo, int level) {
  if (level < 0) on_error_exit(cinfo);  // a warning: corrupt or truncated data
}

std::vector<uint8_t> read_file(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) throw Error(file.string() + ": file not found");
  if (std::filesystem::is_directory(file, ec)) throw Error(file.string() + ": is a directory, not a file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(file.string() + ": cannot open for reading");
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Returns false after a libjpeg error (message in err.message).
bool decode_impl(jpeg_decompress_struct& cinfo, ErrorMgr& err, const std::vector<uint8_t>& bytes, ImageRGB& out) {
  if (setjmp(err.jump)) return false;
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, bytes.data(), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&cinfo, TRUE);
  const uint64_t w = cinfo.image_width, h = cinfo.image_height;
  err.plain = true;
  if (w > kMaxSide || h > kMaxSide || w * h * 3 > kMaxBytes) {
    std::snprintf(err.message, sizeof err.message, "JPEG declares a %llux%llu image, beyond the limit of %u pixels a side or %llu bytes",
                  (unsigned long long)w, (unsigned long long)h, kMaxSide, (unsigned long long)kMaxBytes);
    return false;
  }
  if (cinfo.arith_code) {
    std::snprintf(err.message, sizeof err.message, "arithmetic-coded JPEG is not supported (only Huffman coding)");
    return false;
  }
  if (w * h > kMaxPixelsPerByte * bytes.size()) {
    std::snprintf(err.message, sizeof err.message,
                  "JPEG declares a %llux%llu image, more than its %zu bytes can hold (at most %llu pixels a byte): corrupt",
                  (unsigned long long)w, (unsigned long long)h, bytes.size(), (unsigned long long)kMaxPixelsPerByte);
    return false;
  }
  err.plain = false;
  if (cinfo.jpeg_color_space == JCS_CMYK || cinfo.jpeg_color_space == JCS_YCCK) {
    std::snprintf(err.message, sizeof err.message, "CMYK JPEG where an RGB image was expected");
    return false;
  }
  cinfo.out_color_space = JCS_RGB;  // grey is expanded to RGB
  jpeg_start_decompress(&cinfo);
  if (cinfo.output_components != 3) {
    std::snprintf(err.message, sizeof err.message, "%d output components", cinfo.output_components);
    return false;
  }
  out.width = int(cinfo.output_width);
  out.height = int(cinfo.output_height);
  out.rgb.resize(size_t(out.width) * size_t(out.height) * 3);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = out.rgb.data() + size_t(cinfo.output_scanline) * size_t(out.width) * 3;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  return true;
}

bool encode_impl(jpeg_compress_struct& cinfo, ErrorMgr& err, const ImageRGB& img, int quality, unsigned char** buf,
                 unsigned long* size) {
  if (setjmp(err.jump)) return false;
  jpeg_create_compress(&cinfo);
  jpeg_mem_dest(&cinfo, buf, size);
  cinfo.image_width = JDIMENSION(img.width);
  cinfo.image_height = JDIMENSION(img.height);
  cinfo.input_components = 3;
  cinfo.in_color_space = JCS_RGB;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, quality, TRUE);
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(img.rgb.data() + size_t(cinfo.next_scanline) * size_t(img.width) * 3);
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  return true;
}

}  // namespace

ImageRGB read_jpeg_rgb(const std::filesystem::path& file) {
  const std::vector<uint8_t> bytes = read_file(file);
  if (bytes.size() < 3 || bytes[0] != 0xFF || bytes[1] != 0xD8)
    throw Error(file.string() + (bytes.empty() ? ": empty file, not a JPEG" : ": not a JPEG file (bad signature)"));
  jpeg_decompress_struct cinfo;
  std::memset(&cinfo, 0, sizeof cinfo);
  ErrorMgr err;
  cinfo.err = jpeg_std_error(&err.pub);
  err.pub.error_exit = on_error_exit;
  err.pub.emit_message = on_emit_message;
  ImageRGB out;
  const bool ok = decode_impl(cinfo, err, bytes, out);
  jpeg_destroy_decompress(&cinfo);
  if (!ok)
    throw Error(file.string() + (err.plain ? ": " : ": corrupt or truncated JPEG: ") + printable(err.message));
  return out;
}

void write_jpeg_rgb(const std::filesystem::path& file, const ImageRGB& image, int quality) {
  if (image.width <= 0 || image.height <= 0 || image.rgb.size() != size_t(image.width) * size_t(image.height) * 3)
    throw Error(file.string() + ": cannot write an empty or inconsistent image");
  if (quality < 1 || quality > 100) throw Error(file.string() + ": JPEG quality must be in 1..100");
  jpeg_compress_struct cinfo;
  std::memset(&cinfo, 0, sizeof cinfo);
  ErrorMgr err;
  cinfo.err = jpeg_std_error(&err.pub);
  err.pub.error_exit = on_error_exit;
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  const bool ok = encode_impl(cinfo, err, image, quality, &buf, &size);
  jpeg_destroy_compress(&cinfo);
  if (!ok) {
    std::free(buf);
    throw Error(file.string() + ": JPEG encoding failed: " + err.message);
  }
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (out) out.write(reinterpret_cast<const char*>(buf), std::streamsize(size));
  std::free(buf);
  if (!out) throw Error(file.string() + ": cannot open for writing");
  out.close();
  if (!out) throw Error(file.string() + ": write error (disk full?)");
}

}  // namespace epc::data
