/* An LD_PRELOAD library that makes the tools meet the failures of real disks, for the fault
 * tests (tests/test_fault_io.cpp): it sits between the tools and the C library and fails
 * chosen calls with the errno a full disk, a quota, a failing device or a read-only mount
 * gives, so the tools' own code paths run exactly as they would there. Environment:
 *
 *   HV_FAULT_WRITE=ERRNO:BYTES:TEXT  write/pwrite to a file whose path holds TEXT fail with
 *                                    ERRNO once BYTES bytes went to such files (ENOSPC, EDQUOT,
 *                                    EIO)
 *   HV_FAULT_FSYNC=ERRNO:TEXT        fsync/fdatasync of such a file fail (NFS and quotas report
 *                                    there)
 *   HV_FAULT_READ=ERRNO:TEXT         read/pread of such a file fail (EIO: a bad sector)
 *   HV_FAULT_READONLY=DIR            every call that would change something under DIR fails with
 *                                    EROFS (tests run as root, where chmod stops nothing)
 *
 * Calls the C library makes internally (fopen's own open) are not seen; hv's writes and reads
 * of stores and frames go through the calls below. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

static int errno_named(const char* name) {
  if (strncmp(name, "ENOSPC", 6) == 0) return ENOSPC;
  if (strncmp(name, "EDQUOT", 6) == 0) return EDQUOT;
  if (strncmp(name, "EIO", 3) == 0) return EIO;
  if (strncmp(name, "EROFS", 5) == 0) return EROFS;
  return EIO;
}

/* "ERRNO:TEXT" or "ERRNO:BYTES:TEXT" from the environment. */
struct rule {
  int active, error;
  long long bytes;
  const char* text;
};

static struct rule parse_rule(const char* variable, int with_bytes) {
  struct rule r = {0, 0, 0, NULL};
  const char* value = getenv(variable);
  if (value == NULL || *value == '\0') return r;
  const char* colon = strchr(value, ':');
  if (colon == NULL) return r;
  r.error = errno_named(value);
  if (with_bytes) {
    r.bytes = atoll(colon + 1);
    colon = strchr(colon + 1, ':');
    if (colon == NULL) return r;
  }
  r.text = colon + 1;
  r.active = 1;
  return r;
}

static int fd_matches(int fd, const char* text) {
  char link[64], path[4096];
  snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
  const ssize_t n = readlink(link, path, sizeof path - 1);
  if (n <= 0) return 0;
  path[n] = '\0';
  return strstr(path, text) != NULL;
}

static int under_readonly(const char* path) {
  const char* dir = getenv("HV_FAULT_READONLY");
  if (dir == NULL || *dir == '\0' || path == NULL) return 0;
  char absolute[4096];
  if (path[0] != '/') {
    if (getcwd(absolute, sizeof absolute) == NULL) return 0;
    strncat(absolute, "/", sizeof absolute - strlen(absolute) - 1);
    strncat(absolute, path, sizeof absolute - strlen(absolute) - 1);
    path = absolute;
  }
  return strstr(path, dir) != NULL;
}

/* The C library's own `name`, found once. */
#define NEXT(name)                                 \
  static __typeof__(name)* next_##name = NULL;     \
  if (next_##name == NULL) next_##name = (__typeof__(name)*)dlsym(RTLD_NEXT, #name)

static long long written_so_far = 0;

static int write_fails(int fd, size_t size) {
  static struct rule r;
  static int parsed = 0;
  if (!parsed) {
    r = parse_rule("HV_FAULT_WRITE", 1);
    parsed = 1;
  }
  if (!r.active || size == 0 || !fd_matches(fd, r.text)) return 0;
  if (written_so_far + (long long)size > r.bytes) {
    errno = r.error;
    return 1;
  }
  __atomic_add_fetch(&written_so_far, (long long)size, __ATOMIC_RELAXED);
  return 0;
}

static int read_fails(int fd) {
  static struct rule r;
  static int parsed = 0;
  if (!parsed) {
    r = parse_rule("HV_FAULT_READ", 0);
    parsed = 1;
  }
  if (!r.active || !fd_matches(fd, r.text)) return 0;
  errno = r.error;
  return 1;
}

static int fsync_fails(int fd) {
  static struct rule r;
  static int parsed = 0;
  if (!parsed) {
    r = parse_rule("HV_FAULT_FSYNC", 0);
    parsed = 1;
  }
  if (!r.active || !fd_matches(fd, r.text)) return 0;
  errno = r.error;
  return 1;
}

static int refuse_readonly(const char* path) {
  if (!under_readonly(path)) return 0;
  errno = EROFS;
  return 1;
}

ssize_t write(int fd, const void* data, size_t size) {
  NEXT(write);
  if (write_fails(fd, size)) return -1;
  return next_write(fd, data, size);
}

ssize_t pwrite(int fd, const void* data, size_t size, off_t offset) {
  NEXT(pwrite);
  if (write_fails(fd, size)) return -1;
  return next_pwrite(fd, data, size, offset);
}

ssize_t pwrite64(int fd, const void* data, size_t size, off_t offset) {
  NEXT(pwrite64);
  if (write_fails(fd, size)) return -1;
  return next_pwrite64(fd, data, size, offset);
}

size_t fwrite(const void* data, size_t size, size_t count, FILE* stream) {
  NEXT(fwrite);
  if (write_fails(fileno(stream), size * count)) return 0;
  return next_fwrite(data, size, count, stream);
}

int fsync(int fd) {
  NEXT(fsync);
  if (fsync_fails(fd)) return -1;
  return next_fsync(fd);
}

int fdatasync(int fd) {
  NEXT(fdatasync);
  if (fsync_fails(fd)) return -1;
  return next_fdatasync(fd);
}

ssize_t read(int fd, void* data, size_t size) {
  NEXT(read);
  if (read_fails(fd)) return -1;
  return next_read(fd, data, size);
}

ssize_t pread(int fd, void* data, size_t size, off_t offset) {
  NEXT(pread);
  if (read_fails(fd)) return -1;
  return next_pread(fd, data, size, offset);
}

ssize_t pread64(int fd, void* data, size_t size, off_t offset) {
  NEXT(pread64);
  if (read_fails(fd)) return -1;
  return next_pread64(fd, data, size, offset);
}

/* Opening for anything but reading changes the directory or the file. */
static int opens_for_change(int flags) {
  return (flags & (O_WRONLY | O_RDWR | O_CREAT | O_TRUNC | O_APPEND)) != 0;
}

#define OPEN_WRAPPER(name)                                              \
  int name(const char* path, int flags, ...) {                          \
    NEXT(name);                         \
    mode_t mode = 0;                                                    \
    if (flags & (O_CREAT | O_TMPFILE)) {                                \
      va_list args;                                                     \
      va_start(args, flags);                                            \
      mode = (mode_t)va_arg(args, int);                                 \
      va_end(args);                                                     \
    }                                                                   \
    if (opens_for_change(flags) && refuse_readonly(path)) return -1;    \
    return next_##name(path, flags, mode);                              \
  }
OPEN_WRAPPER(open)
OPEN_WRAPPER(open64)

#define OPENAT_WRAPPER(name)                                              \
  int name(int dirfd, const char* path, int flags, ...) {                 \
    NEXT(name);                      \
    mode_t mode = 0;                                                      \
    if (flags & (O_CREAT | O_TMPFILE)) {                                  \
      va_list args;                                                       \
      va_start(args, flags);                                              \
      mode = (mode_t)va_arg(args, int);                                   \
      va_end(args);                                                       \
    }                                                                     \
    if (opens_for_change(flags) && refuse_readonly(path)) return -1;      \
    return next_##name(dirfd, path, flags, mode);                         \
  }
OPENAT_WRAPPER(openat)
OPENAT_WRAPPER(openat64)

int creat(const char* path, mode_t mode) {
  NEXT(creat);
  if (refuse_readonly(path)) return -1;
  return next_creat(path, mode);
}

FILE* fopen(const char* path, const char* mode) {
  NEXT(fopen);
  if (strpbrk(mode, "wa+") != NULL && refuse_readonly(path)) return NULL;
  return next_fopen(path, mode);
}

FILE* fopen64(const char* path, const char* mode) {
  NEXT(fopen64);
  if (strpbrk(mode, "wa+") != NULL && refuse_readonly(path)) return NULL;
  return next_fopen64(path, mode);
}

int mkdir(const char* path, mode_t mode) {
  NEXT(mkdir);
  if (refuse_readonly(path)) return -1;
  return next_mkdir(path, mode);
}

int rename(const char* from, const char* to) {
  NEXT(rename);
  if (refuse_readonly(from) || refuse_readonly(to)) return -1;
  return next_rename(from, to);
}

int link(const char* from, const char* to) {
  NEXT(link);
  if (refuse_readonly(to)) return -1;
  return next_link(from, to);
}

int unlink(const char* path) {
  NEXT(unlink);
  if (refuse_readonly(path)) return -1;
  return next_unlink(path);
}

int unlinkat(int dirfd, const char* path, int flags) {
  NEXT(unlinkat);
  if (refuse_readonly(path)) return -1;
  return next_unlinkat(dirfd, path, flags);
}

int remove(const char* path) {
  NEXT(remove);
  if (refuse_readonly(path)) return -1;
  return next_remove(path);
}

int rmdir(const char* path) {
  NEXT(rmdir);
  if (refuse_readonly(path)) return -1;
  return next_rmdir(path);
}

int truncate(const char* path, off_t size) {
  NEXT(truncate);
  if (refuse_readonly(path)) return -1;
  return next_truncate(path, size);
}
