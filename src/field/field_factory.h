#pragma once
// Opens a light source (a capture manifest, or a .pfield) as the requested illumination field.
#include <filesystem>
#include <memory>
#include <string>

#include "capture/capture.h"
#include "field/illumination_field.h"

namespace pf {

struct FieldRequest {
  std::string field;     // single | nearest | uniform | nonuniform; empty: the source's default
  std::string probe_id;  // for single
  // false: a .pfield with its indirect part, asked for its non-uniform field, opens without decoding
  // the capture's probes (the field reads only the file; the capture then holds positions, plane and
  // projection, no pixels). Commands that read the probes themselves (report, serve) keep true.
  bool probe_images = true;
};

struct OpenedField {
  std::shared_ptr<const Capture> capture;  // the capture behind the field (may be null for .pfield-only)
  std::unique_ptr<IlluminationField> field;
  std::string units = "mm";
};

bool is_pfield_path(const std::filesystem::path& source);
// The default field of a source: nonuniform for a .pfield, uniform for a manifest.
std::string default_field_for(const std::filesystem::path& source);
OpenedField open_field(const std::filesystem::path& source, const FieldRequest& request);
// For a capture already loaded (tests, Python, several fields over one load).
std::unique_ptr<IlluminationField> make_capture_field(std::shared_ptr<const Capture> capture,
                                                      const FieldRequest& request);

}  // namespace pf
