// DirLock: a second holder of an output folder is refused with the first holder's pid and command.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include "engine/core/dir_lock.hpp"
#include "engine/core/error.hpp"

namespace fs = std::filesystem;
using td::engine::DirLock;

namespace {
fs::path freshDir(const char* name) {
  const fs::path d = fs::temp_directory_path() / (std::string(name) + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}
}  // namespace

TEST(DirLock, CreatesFolderAndReleasesOnDestruction) {
  const fs::path d = freshDir("td_lock_a");
  {
    DirLock lock(d.string());
    EXPECT_TRUE(lock.held());
    EXPECT_TRUE(fs::exists(d / td::engine::kDirLockName));
    EXPECT_EQ(fs::file_size(d / td::engine::kDirLockName), 0u);  // bytes never depend on the holder
    EXPECT_THROW(DirLock second(d.string()), td::engine::Error);  // a second open file description
  }
  DirLock again(d.string());  // released by the first one's destructor
  EXPECT_TRUE(again.held());
  DirLock moved = std::move(again);
  EXPECT_TRUE(moved.held());
  EXPECT_FALSE(again.held());
  fs::remove_all(d);
}

TEST(DirLock, SecondProcessIsRefusedNamingTheHolder) {
  const fs::path d = freshDir("td_lock_b");
  int ready[2], go[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(go), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    DirLock lock(d.string());
    char c = 'r';
    if (::write(ready[1], &c, 1) != 1) ::_exit(3);
    if (::read(go[0], &c, 1) != 1) ::_exit(4);
    ::_exit(0);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  try {
    DirLock lock(d.string());
    ADD_FAILURE() << "the folder was locked twice";
  } catch (const td::engine::Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("in use by another trajdiff process"), std::string::npos) << msg;
    EXPECT_NE(msg.find("pid " + std::to_string(child)), std::string::npos) << msg;
    EXPECT_NE(msg.find(d.string()), std::string::npos) << msg;
  }
  ASSERT_EQ(::write(go[1], &c, 1), 1);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  DirLock after(d.string());  // the child's exit dropped its lock
  EXPECT_TRUE(after.held());
  fs::remove_all(d);
}
