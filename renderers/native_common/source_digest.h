// The digest of the sources a binary was built from (source_digest.cmake: visreuse_source_digest), defined
// in the build's generated source_digest.cpp; --version prints it, so the batch's cache keys change with it.
#pragma once

namespace vr {
const char* sourceDigest();
}
