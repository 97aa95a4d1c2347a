/* LD_PRELOAD shim for the clock-step test: CLOCK_REALTIME (the system clock, which rcutils
 * reads for ROS time) is offset by the int64 nanoseconds stored in the file named by
 * CLOCK_STEP_FILE, read through a shared mapping on every call, so that writing the file steps
 * the process's system clock forward or back at once.  CLOCK_MONOTONIC (the steady clock) is
 * left alone, as an NTP step leaves it. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

static volatile int64_t *offset_ns;
static int (*real_clock_gettime)(clockid_t, struct timespec *);

static void init(void) {
  const char *path = getenv("CLOCK_STEP_FILE");
  real_clock_gettime = (int (*)(clockid_t, struct timespec *))dlsym(RTLD_NEXT, "clock_gettime");
  if (path != NULL) {
    int fd = open(path, O_RDONLY);
    if (fd >= 0) {
      void *p = mmap(NULL, sizeof(int64_t), PROT_READ, MAP_SHARED, fd, 0);
      if (p != MAP_FAILED) offset_ns = (volatile int64_t *)p;
      close(fd);
    }
  }
}

int clock_gettime(clockid_t clk, struct timespec *ts) {
  if (real_clock_gettime == NULL) init();
  int r = real_clock_gettime(clk, ts);
  if (r == 0 && offset_ns != NULL && (clk == CLOCK_REALTIME || clk == CLOCK_REALTIME_COARSE)) {
    int64_t ns = (int64_t)ts->tv_sec * 1000000000LL + ts->tv_nsec + *offset_ns;
    ts->tv_sec = (time_t)(ns / 1000000000LL);
    ts->tv_nsec = (long)(ns % 1000000000LL);
  }
  return r;
}
