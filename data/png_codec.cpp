#include "data/png_codec.hpp"

#include <png.h>

#include <atomic>
#include <bit>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <system_error>

#include "data/kitti_io.hpp"
#include "engine/error.hpp"

namespace epc::data {
namespace {

// libpng reports errors by longjmp to the setjmp in the function that drives it. The
// drivers below hold no C++ objects with destructors between setjmp and the libpng calls,
// and only return false after a longjmp, so nothing is skipped or read stale.
struct ReadCtx {
  const uint8_t* data = nullptr;
  size_t size = 0, pos = 0;
  char error[256] = {0};
  bool over_limit = false;  // the error is a size limit, not corruption
};

struct WriteCtx {
  std::vector<uint8_t>* out = nullptr;
  char error[256] = {0};
};

void on_error(png_structp png, png_const_charp msg) {
  char* dst = static_cast<char*>(png_get_error_ptr(png));
  std::snprintf(dst, 256, "%s", msg ? msg : "libpng error");
  png_longjmp(png, 1);
}

void on_warning(png_structp, png_const_charp) {}  // ancillary-chunk warnings do not matter here

void on_read(png_structp png, png_bytep out, size_t n) {
  auto* ctx = static_cast<ReadCtx*>(png_get_io_ptr(png));
  if (ctx->size - ctx->pos < n) png_error(png, "truncated file (unexpected end of data)");
  std::memcpy(out, ctx->data + ctx->pos, n);
  ctx->pos += n;
}

void on_write(png_structp png, png_bytep in, size_t n) {
  auto* ctx = static_cast<WriteCtx*>(png_get_io_ptr(png));
  ctx->out->insert(ctx->out->end(), in, in + n);
}

void on_flush(png_structp) {}

std::atomic<int> g_compression_level{6};

constexpr uint32_t kMaxSide = 1u << 15;
constexpr size_t kMaxBytes = size_t(1) << 31;
// zlib's deflate packs at most 1032:1 (RFC 1951: a 258-byte match in 2 bits, at best), so a PNG
// of N bytes holds at most ~1032 N bytes of filtered rows; a header declaring more is corrupt,
// and rejecting it keeps a 100-byte file from allocating gigabytes before libpng notices.
constexpr uint64_t kMaxDeflateRatio = 1032;

// Fails (before any pixel storage is allocated) when the header declares more than the limits
// or than the file can hold.
void check_declared_size(png_structp png, ReadCtx& ctx, const PngHeader& h) {
  const uint64_t w = uint32_t(h.width), hgt = uint32_t(h.height);
  const int samples = h.palette ? 1 : h.channels;
  const uint64_t row_bytes = (w * uint64_t(samples) * uint64_t(h.bit_depth) + 7) / 8;
  const uint64_t filtered = hgt * (row_bytes + 1);  // a filter byte per row
  ctx.over_limit = true;
  if (w > kMaxSide || hgt > kMaxSide) {
    std::snprintf(ctx.error, sizeof ctx.error, "PNG declares a %llux%llu image, beyond the limit of %u pixels a side",
                  (unsigned long long)w, (unsigned long long)hgt, kMaxSide);
    png_longjmp(png, 1);
  }
  if (filtered > kMaxDeflateRatio * ctx.size) {
    std::snprintf(ctx.error, sizeof ctx.error,
                  "PNG declares a %llux%llu image (%llu bytes of rows), more than its %zu bytes can hold "
                  "(deflate packs at most %llu:1): corrupt",
                  (unsigned long long)w, (unsigned long long)hgt, (unsigned long long)filtered, ctx.size,
                  (unsigned long long)kMaxDeflateRatio);
    png_longjmp(png, 1);
  }
  ctx.over_limit = false;
}

std::vector<uint8_t> read_whole_file(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) throw Error(file.string() + ": file not found");
  if (std::filesystem::is_directory(file, ec)) throw Error(file.string() + ": is a directory, not a file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(file.string() + ": cannot open for reading");
  in.seekg(0, std::ios::end);
  const std::streamoff n = in.tellg();
  if (n < 0) throw Error(file.string() + ": cannot determine the file size");
  in.seekg(0, std::ios::beg);
  std::vector<uint8_t> bytes(static_cast<size_t>(n));
  if (n > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), n))
    throw Error(file.string() + ": read error");
  return bytes;
}

void fill_header(png_structp png, png_infop info, PngHeader& h) {
  h.width = static_cast<int>(png_get_image_width(png, info));
  h.height = static_cast<int>(png_get_image_height(png, info));
  h.bit_depth = png_get_bit_depth(png, info);
  const int ct = png_get_color_type(png, info);
  h.palette = ct == PNG_COLOR_TYPE_PALETTE;
  switch (ct) {
    case PNG_COLOR_TYPE_GRAY: h.channels = 1; break;
    case PNG_COLOR_TYPE_GRAY_ALPHA: h.channels = 2; break;
    case PNG_COLOR_TYPE_RGB: h.channels = 3; break;
    case PNG_COLOR_TYPE_RGB_ALPHA: h.channels = 4; break;
    case PNG_COLOR_TYPE_PALETTE: h.channels = 3; break;
    default: h.channels = 0;
  }
}

// Returns false after a libpng error (message in ctx.error).
bool decode_impl(png_structp png, png_infop info, ReadCtx& ctx, PngPixels& out,
                 std::vector<png_bytep>& rows, bool header_only) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_read_fn(png, &ctx, on_read);
  png_set_user_limits(png, 0x7fffffff, 0x7fffffff);  // PNG's own maximum: check_declared_size says more
  png_read_info(png, info);
  fill_header(png, info, out.stored);
  check_declared_size(png, ctx, out.stored);
  if (header_only) return true;

  if (out.stored.palette) png_set_palette_to_rgb(png);
  if (png_get_color_type(png, info) == PNG_COLOR_TYPE_GRAY && out.stored.bit_depth < 8)
    png_set_expand_gray_1_2_4_to_8(png);
  if (out.stored.bit_depth == 16 && std::endian::native == std::endian::little) png_set_swap(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);

  out.width = out.stored.width;
  out.height = out.stored.height;
  out.channels = png_get_channels(png, info);
  out.bit_depth = png_get_bit_depth(png, info);
  const size_t rowbytes = png_get_rowbytes(png, info);
  const size_t expected = size_t(out.width) * size_t(out.channels) * size_t(out.bit_depth / 8);
  if (rowbytes != expected || (out.bit_depth != 8 && out.bit_depth != 16))
    png_error(png, "unsupported sample layout after expansion");
  if (rowbytes * size_t(out.height) > kMaxBytes) {
    ctx.over_limit = true;
    std::snprintf(ctx.error, sizeof ctx.error, "PNG of %dx%d decodes to %zu bytes, beyond the limit of %zu",
                  out.width, out.height, rowbytes * size_t(out.height), kMaxBytes);
    png_longjmp(png, 1);
  }

  rows.resize(size_t(out.height));
  if (out.bit_depth == 8) {
    out.data8.resize(rowbytes * size_t(out.height));
    for (int y = 0; y < out.height; ++y) rows[size_t(y)] = out.data8.data() + size_t(y) * rowbytes;
  } else {
    out.data16.resize(rowbytes / 2 * size_t(out.height));
    for (int y = 0; y < out.height; ++y)
      rows[size_t(y)] = reinterpret_cast<png_bytep>(out.data16.data() + size_t(y) * rowbytes / 2);
  }
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);  // checks the chunks after the image data up to IEND
  return true;
}

PngPixels decode_file(const std::filesystem::path& file, bool header_only) {
  const std::vector<uint8_t> bytes = read_whole_file(file);
  if (bytes.size() < 8 || png_sig_cmp(bytes.data(), 0, 8) != 0)
    throw Error(file.string() + (bytes.empty() ? ": empty file, not a PNG" : ": not a PNG file (bad signature)"));
  ReadCtx ctx;
  ctx.data = bytes.data();
  ctx.size = bytes.size();
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, ctx.error, on_error, on_warning);
  if (!png) throw Error(file.string() + ": cannot create a libpng read struct");
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    throw Error(file.string() + ": cannot create a libpng info struct");
  }
  PngPixels out;
  std::vector<png_bytep> rows;
  const bool ok = decode_impl(png, info, ctx, out, rows, header_only);
  png_destroy_read_struct(&png, &info, nullptr);
  if (!ok) throw Error(file.string() + (ctx.over_limit ? ": " : ": corrupt or truncated PNG: ") + printable(ctx.error));
  return out;
}

bool encode_impl(png_structp png, png_infop info, WriteCtx& ctx, int width, int height, int channels,
                 int bit_depth, std::vector<png_bytep>& rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, &ctx, on_write, on_flush);
  static constexpr int kTypes[] = {PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB,
                                   PNG_COLOR_TYPE_RGB_ALPHA};
  png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), bit_depth, kTypes[channels - 1],
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, g_compression_level.load());
  png_write_info(png, info);
  if (bit_depth == 16 && std::endian::native == std::endian::little) png_set_swap(png);
  png_write_image(png, rows.data());
  png_write_end(png, nullptr);
  return true;
}

}  // namespace

std::string describe_png_layout(int channels, int bit_depth) {
  const char* kind = channels == 1   ? "grey"
                     : channels == 2 ? "grey+alpha"
                     : channels == 3 ? "RGB"
                     : channels == 4 ? "RGBA"
                                     : "unknown";
  return std::to_string(bit_depth) + "-bit " + kind + " (" + std::to_string(channels) + " channel" +
         (channels == 1 ? "" : "s") + ")";
}

PngHeader png_read_header(const std::filesystem::path& file) { return decode_file(file, true).stored; }

PngPixels png_decode(const std::filesystem::path& file) { return decode_file(file, false); }

void png_encode(const std::filesystem::path& file, int width, int height, int channels, int bit_depth,
                const uint8_t* data8, const uint16_t* data16) {
  if (width <= 0 || height <= 0 || uint32_t(width) > kMaxSide || uint32_t(height) > kMaxSide)
    throw Error(file.string() + ": cannot write a " + std::to_string(width) + "x" + std::to_string(height) +
                " PNG");
  if (channels < 1 || channels > 4 || (bit_depth != 8 && bit_depth != 16))
    throw Error(file.string() + ": unsupported PNG layout " + describe_png_layout(channels, bit_depth));
  if ((bit_depth == 8 && !data8) || (bit_depth == 16 && !data16))
    throw Error(file.string() + ": no pixel data to write");

  std::vector<uint8_t> encoded;
  WriteCtx ctx;
  ctx.out = &encoded;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, ctx.error, on_error, on_warning);
  if (!png) throw Error(file.string() + ": cannot create a libpng write struct");
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    throw Error(file.string() + ": cannot create a libpng info struct");
  }
  const size_t row_samples = size_t(width) * size_t(channels);
  std::vector<png_bytep> rows(static_cast<size_t>(height));
  for (int y = 0; y < height; ++y) {
    rows[size_t(y)] = bit_depth == 8
                          ? const_cast<png_bytep>(data8 + size_t(y) * row_samples)
                          : reinterpret_cast<png_bytep>(const_cast<uint16_t*>(data16 + size_t(y) * row_samples));
  }
  const bool ok = encode_impl(png, info, ctx, width, height, channels, bit_depth, rows);
  png_destroy_write_struct(&png, &info);
  if (!ok) throw Error(file.string() + ": PNG encoding failed: " + ctx.error);

  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(file.string() + ": cannot open for writing");
  out.write(reinterpret_cast<const char*>(encoded.data()), std::streamsize(encoded.size()));
  out.close();
  if (!out) throw Error(file.string() + ": write error (disk full?)");
}

void set_png_compression_level(int level) {
  if (level < 0 || level > 9) throw Error("set_png_compression_level: level " + std::to_string(level) + " not in 0..9");
  g_compression_level.store(level);
}

int png_compression_level() { return g_compression_level.load(); }

}  // namespace epc::data
