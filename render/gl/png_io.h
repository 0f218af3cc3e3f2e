#pragma once
/// @file
/// PNG reading and writing with libpng. Writes go to a temporary name in the same folder and are
/// renamed into place, so a file that exists is always complete.

#include <filesystem>

#include "render/common/image.h"

namespace sluice::render {

/// Writes an 8-bit RGB PNG atomically. Throws InputError if the folder is not writable.
void writePng(const std::filesystem::path& path, const Image& image);

/// Reads a PNG (any bit depth or colour type is converted to 8-bit RGB). Throws InputError.
Image readPng(const std::filesystem::path& path);

}  // namespace sluice::render
