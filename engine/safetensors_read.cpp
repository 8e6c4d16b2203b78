// read_safetensors (engine/checkpoint.hpp), apart from the rest of the checkpoint code: it is
// host-only, so the fuzz build (fuzz/) links it without the engine's device code.
//
// The file is untrusted: the header is checked whole (every size against the file's size,
// products without overflow) before any tensor's storage is allocated, and then each tensor is
// read straight into its own array.
#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "engine/checkpoint.hpp"
#include "engine/error.hpp"

namespace epc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr uint64_t kMaxHeader = 100ull << 20;  // the safetensors reference limit

std::string where(const fs::path& f) { return "checkpoint " + f.string(); }

// A header value as an error message may show it: a number or a string as JSON text, a flat
// array of numbers as "[a, b]", anything else by its type (dump() would recurse into nesting
// that the parser took iteratively, and could be megabytes long).
std::string describe(const json& v) {
  if (v.is_primitive()) return printable(v.dump(-1, ' ', false, json::error_handler_t::replace));
  if (v.is_array() && v.size() <= 8 && std::all_of(v.begin(), v.end(), [](const json& e) { return e.is_number(); }))
    return printable(v.dump());
  return std::string("a JSON ") + v.type_name() + " of " + std::to_string(v.size()) + " entries";
}

struct Entry {
  std::string name;
  Shape shape;
  uint64_t begin = 0, end = 0;  // byte range in the data section
};

}  // namespace

SafeTensors read_safetensors(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(where(file) + ": cannot open");
  in.seekg(0, std::ios::end);
  const std::streamoff end_pos = in.tellg();
  if (end_pos < 0) throw Error(where(file) + ": cannot determine the file size");
  const auto file_size = uint64_t(end_pos);
  in.seekg(0, std::ios::beg);
  if (file_size < 8) throw Error(where(file) + ": truncated (" + std::to_string(file_size) + " bytes, no header length)");
  uint8_t len[8];
  if (!in.read(reinterpret_cast<char*>(len), 8)) throw Error(where(file) + ": read error");
  uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= uint64_t(len[i]) << (8 * i);
  if (n > kMaxHeader) throw Error(where(file) + ": header length " + std::to_string(n) + " exceeds the 100 MiB limit");
  if (n > file_size - 8)
    throw Error(where(file) + ": header length " + std::to_string(n) + " runs past the end of the file (" +
                std::to_string(file_size) + " bytes)");
  std::string text(size_t(n), '\0');
  if (n > 0 && !in.read(text.data(), std::streamsize(n))) throw Error(where(file) + ": read error in the header");
  json header;
  try {
    header = json::parse(text);
  } catch (const json::exception& e) {
    throw Error(where(file) + ": header is not valid JSON: " + printable(e.what()));
  }
  if (!header.is_object()) throw Error(where(file) + ": header is not a JSON object");
  const uint64_t data_size = file_size - 8 - n;
  SafeTensors st;
  std::vector<Entry> entries;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& name = it.key();
    const json& v = it.value();
    if (name == "__metadata__") {
      if (!v.is_object()) throw Error(where(file) + ": __metadata__ is not an object");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string())
          throw Error(where(file) + ": metadata '" + printable(m.key()) + "' is not a string");
        st.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string t = "tensor '" + printable(name) + "'";
    if (!v.is_object() || !v.contains("dtype") || !v.contains("shape") || !v.contains("data_offsets"))
      throw Error(where(file) + ": " + t + " lacks dtype, shape or data_offsets");
    if (!v["dtype"].is_string() || v["dtype"].get<std::string>() != "F32")
      throw Error(where(file) + ": " + t + " has dtype " + describe(v["dtype"]) + "; only F32 is supported");
    const json& shape = v["shape"];
    const json& off = v["data_offsets"];
    if (!shape.is_array() || shape.empty() || shape.size() > 4)
      throw Error(where(file) + ": " + t + " has shape " + describe(shape) + " (rank 1..4 expected)");
    // The element count, without overflow: no tensor can be larger than the data the file holds.
    std::vector<int64_t> dims;
    uint64_t numel = 1;
    bool too_large = false;
    for (const json& d : shape) {
      if (!d.is_number_unsigned()) throw Error(where(file) + ": " + t + " has shape " + describe(shape));
      // Every partial product must fit Shape's int64_t, in Shape::numel's order.
      constexpr auto kMax = uint64_t(std::numeric_limits<int64_t>::max());
      const auto dim = d.get<uint64_t>();
      if (dim > kMax || __builtin_mul_overflow(numel, dim, &numel) || numel > kMax) too_large = true;
      dims.push_back(int64_t(std::min(dim, kMax)));
    }
    if (too_large || numel > data_size / 4)
      throw Error(where(file) + ": " + t + " has shape " + describe(shape) + ": " +
                  (too_large ? std::string("a size of 2^63 or more") : std::to_string(numel) + " elements") +
                  ", more than the " + std::to_string(data_size) + " data bytes of the file hold");
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
      throw Error(where(file) + ": " + t + " has data_offsets " + describe(off));
    const uint64_t b = off[0].get<uint64_t>(), e = off[1].get<uint64_t>();
    if (e < b || e > data_size)
      throw Error(where(file) + ": " + t + " data_offsets [" + std::to_string(b) + ", " + std::to_string(e) +
                  "] lie past the end of the data (" + std::to_string(data_size) + " bytes)");
    const Shape s(dims);
    if (e - b != numel * 4)
      throw Error(where(file) + ": " + t + " data_offsets span " + std::to_string(e - b) + " bytes but shape " +
                  s.str() + " needs " + std::to_string(numel * 4));
    entries.push_back({name, s, b, e});
  }
  std::vector<const Entry*> by_offset;
  for (const Entry& e : entries) by_offset.push_back(&e);
  std::sort(by_offset.begin(), by_offset.end(), [](const Entry* a, const Entry* b) { return a->begin < b->begin; });
  for (size_t i = 1; i < by_offset.size(); ++i)
    if (by_offset[i]->begin < by_offset[i - 1]->end)
      throw Error(where(file) + ": tensor data ranges overlap ('" + printable(by_offset[i - 1]->name) + "' and '" +
                  printable(by_offset[i]->name) + "')");
  // Every size is now bounded by the file's: allocate and read.
  for (const Entry& e : entries) {
    HostArray a{e.shape, std::vector<float>(size_t(e.end - e.begin) / 4)};
    static_assert(sizeof(float) == 4);
    in.seekg(std::streamoff(8 + n + e.begin), std::ios::beg);
    if (e.end > e.begin && !in.read(reinterpret_cast<char*>(a.data.data()), std::streamsize(e.end - e.begin)))
      throw Error(where(file) + ": read error in the data of tensor '" + printable(e.name) + "'");
    st.tensors.emplace(e.name, std::move(a));
  }
  return st;
}

}  // namespace epc
