#include "hsd/model/file_hash.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace hsd {
namespace {

// Test vectors of FIPS 180-2.
TEST(FileHash, KnownDigests) {
  EXPECT_EQ(Sha256Hex(""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(FileHash, FileEqualsBytes) {
  testing::TempDir dir;
  const std::string path = dir.File("a.txt");
  testing::WriteFile(path, "abc");
  EXPECT_EQ(Sha256File(path), Sha256Hex("abc"));
  EXPECT_THROW(Sha256File(dir.File("missing")), std::runtime_error);
}

}  // namespace
}  // namespace hsd
