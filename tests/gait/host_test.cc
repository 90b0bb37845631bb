// Tests of ProcessGoneFromThisHost: this process and another host's are never gone; a child that has
// exited and been reaped is.
#include "gait/host.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

namespace gaitopt {
namespace {

TEST(ProcessGoneFromThisHost, ThisProcessIsNotGone) {
  EXPECT_FALSE(ProcessGoneFromThisHost(HostName(), static_cast<std::int32_t>(getpid())));
}

TEST(ProcessGoneFromThisHost, AReapedChildIsGone) {
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) _exit(0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_TRUE(ProcessGoneFromThisHost(HostName(), child));
}

TEST(ProcessGoneFromThisHost, AnotherHostsProcessIsNeverJudged) {
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) _exit(0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_FALSE(ProcessGoneFromThisHost(HostName() + "-elsewhere", child));
  EXPECT_FALSE(ProcessGoneFromThisHost(HostName(), 0));
}

}  // namespace
}  // namespace gaitopt
