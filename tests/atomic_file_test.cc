// WriteFileAtomically with its content in pieces (as hsd simulate writes
// the rows of a run while it integrates): the file is the pieces in order,
// and a producer that throws leaves the previous file and no temporary file.
#include "hsd/model/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "test_util.h"

namespace hsd {
namespace {

// The names in dir other than the target's: temporary files left behind.
int OtherFiles(const testing::TempDir& dir, const std::string& target) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    n += e.path().filename() != target;
  }
  return n;
}

TEST(AtomicFile, PiecesAreWrittenInOrder) {
  testing::TempDir dir;
  const std::string path = dir.File("out.csv");
  testing::WriteFile(path, "previous\n");
  WriteFileAtomically(path, [](const WritePiece& write) {
    write("t,u\n");
    write("");
    write("0,1\n0.001,2\n");
  });
  EXPECT_EQ(testing::ReadFile(path), "t,u\n0,1\n0.001,2\n");
  EXPECT_EQ(std::filesystem::status(path).permissions(),
            std::filesystem::perms(0644));
  EXPECT_EQ(OtherFiles(dir, "out.csv"), 0);
}

TEST(AtomicFile, AProducerThatThrowsLeavesThePreviousFile) {
  testing::TempDir dir;
  const std::string path = dir.File("out.csv");
  testing::WriteFile(path, "previous\n");
  try {
    WriteFileAtomically(path, [](const WritePiece& write) {
      write("t,u\n0,1\n");
      throw std::runtime_error("the run failed");
    });
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "the run failed");
  }
  EXPECT_EQ(testing::ReadFile(path), "previous\n");
  EXPECT_EQ(OtherFiles(dir, "out.csv"), 0);
}

}  // namespace
}  // namespace hsd
