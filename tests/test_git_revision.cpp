// Every model file records the revision of the source it was built from
// (cmake/GitRevision.cmake): a real revision of this checkout, never "unknown" in a git checkout.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "infer/build_info.h"
#include "infer/model_file.h"
#include "support/test_support.h"

namespace posemend::test_git_revision {
namespace {

namespace fs = std::filesystem;

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

TEST(GitRevision, EveryModelFileRecordsTheBuildsRevision) {
  const std::string dir = test::temp_dir("git_revision");
  ModelFile m;
  m.spec.width = 4;
  m.model = nn::build_model(m.spec);
  m.pipeline = {{"fps", 30.0}};
  m.training = {{"seed", 1}};  // no git_revision given: save_model records the build's
  save_model(dir + "/m.h5", m);
  EXPECT_EQ(load_model(dir + "/m.h5").training.at("git_revision"), std::string(build_git_revision()));
  m.training["git_revision"] = "abc1234";  // a re-saved model keeps the revision it was trained with
  save_model(dir + "/k.h5", m);
  EXPECT_EQ(load_model(dir + "/k.h5").training.at("git_revision"), "abc1234");
  fs::remove_all(dir);
}

TEST(GitRevision, IsARevisionOfThisCheckoutWhenTheSourceIsOne) {
  const std::string src = test::source_dir();
  std::string top;
  if (!fs::exists(src + "/.git") || test::run_command("git -C '" + src + "' rev-parse --show-toplevel", &top) != 0)
    GTEST_SKIP() << src << " is not a git checkout (or git is absent): the build records \"unknown\" there";
  const std::string revision(build_git_revision());
  ASSERT_NE(revision, "unknown") << "the source is a git checkout, but the build recorded no revision";
  // describe's output (a hash, or tag-N-gHASH, optionally -dirty) names a commit of this repository.
  std::string commit = revision;
  if (commit.size() > 6 && commit.compare(commit.size() - 6, 6, "-dirty") == 0) commit.resize(commit.size() - 6);
  std::string out;
  EXPECT_EQ(test::run_command("git -C '" + src + "' rev-parse --verify --quiet '" + commit + "^{commit}'", &out), 0)
      << revision << ": " << out;
  EXPECT_FALSE(trimmed(out).empty());
}

}  // namespace
}  // namespace posemend::test_git_revision
