/* qemu_sockopt_shim.c: LD_PRELOAD shim for the cross HIL test only (never installed).
 *
 * qemu-user (Debian 12: 7.2) does not translate setsockopt(SOL_SOCKET, SO_TIMESTAMPNS) and
 * SO_RXQ_OVFL and answers ENOPROTOOPT, which the UDP tunnel port treats as fatal. A real aarch64
 * kernel supports both. This shim turns exactly that answer into success, so the translated
 * firmware opens its port; its receive path then sees no kernel timestamp and uses its clock, as
 * udp_tunnel_port.cpp already does when a datagram carries none. Any other option or error passes
 * through unchanged. Built by cross_hil_test.py with the cross compiler. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <sys/socket.h>

typedef int (*setsockopt_fn)(int, int, int, const void*, socklen_t);

int setsockopt(int fd, int level, int name, const void* value, socklen_t length) {
  static setsockopt_fn real = 0;
  if (real == 0) {
    real = (setsockopt_fn)dlsym(RTLD_NEXT, "setsockopt");
  }
  const int rc = real(fd, level, name, value, length);
  if (rc != 0 && errno == ENOPROTOOPT && level == SOL_SOCKET &&
      (name == SO_TIMESTAMPNS || name == SO_RXQ_OVFL)) {
    errno = 0;
    return 0;
  }
  return rc;
}
