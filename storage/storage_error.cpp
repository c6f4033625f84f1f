#include "storage/storage_error.hpp"

namespace fogrig::storage {

std::string_view to_string(StorageErrorKind k) {
  switch (k) {
    case StorageErrorKind::other:
      return "other";
    case StorageErrorKind::disk_full:
      return "disk_full";
    case StorageErrorKind::busy:
      return "busy";
    case StorageErrorKind::corrupt:
      return "corrupt";
    case StorageErrorKind::io:
      return "io";
    case StorageErrorKind::constraint:
      return "constraint";
    case StorageErrorKind::not_found:
      return "not_found";
  }
  return "other";
}

}  // namespace fogrig::storage
