#pragma once
#include <stdexcept>
#include <string>
#include <string_view>

#include <vulkan/vulkan.h>

namespace epc {

// Every failure the engine reports to its user: bad shapes, missing devices, device limits,
// out-of-memory. The message names the op or tensor and the sizes involved.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A dispatch would bind a tensor larger than one storage-buffer binding may be on this device
// (maxStorageBufferRange, Recorder::dispatch): the op records that tensor whole instead of in
// slices. A type of its own, so that callers can tell it from other failures without reading
// the message.
class BindingRangeError : public Error {
 public:
  using Error::Error;
};

// `text` (bytes from a file: a key, a line, a value) as an error message may quote it: printable
// UTF-8 is kept, every other byte (controls, DEL, bytes of invalid or overlong UTF-8, C1 controls)
// becomes \xNN and a backslash \\, so a corrupt file cannot put raw bytes on a terminal and two
// different texts never print the same. Longer than max_bytes, it is cut there and "..." added.
std::string printable(std::string_view text, size_t max_bytes = 200);

const char* vk_result_name(VkResult r);

// Throws Error("<what>: <VkResult name>") unless r is VK_SUCCESS.
void vk_check(VkResult r, const char* what);

}  // namespace epc
