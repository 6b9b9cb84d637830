/* LD_PRELOAD shim for user-mode Linux 6.1 on hosts with a large XSAVE area (Intel AMX).
 *
 * UML saves and restores its guest processes' FPU state with ptrace(PTRACE_{GET,SET}REGSET,
 * NT_X86_XSTATE) and a buffer of fixed size. The host kernel truncates a GETREGSET to that size, but
 * refuses (EFAULT) a SETREGSET whose size is not the host's full user xstate size, which is larger on
 * CPUs with AMX tile data (about 11 KiB). UML then kills its init ("ptrace set fp regs failed,
 * errno = 14") before the guest runs a single instruction.
 *
 * This shim completes such a SETREGSET: it reads the traced process's current full xstate, overlays the
 * bytes UML gave (the legacy, AVX and AVX-512 parts, which come first in the standard format) and writes
 * the full area. The part beyond UML's buffer is AMX state, which guest processes never enable (they have
 * no arch_prctl(ARCH_REQ_XCOMP_PERM) permission on the host), so nothing of theirs is lost. Every other
 * ptrace request goes to glibc unchanged. Host-only tool code, built by run-in-vcan-guest.sh.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <elf.h>
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ptrace.h>
#include <sys/types.h>
#include <sys/uio.h>

#ifndef NT_X86_XSTATE
#define NT_X86_XSTATE 0x202
#endif

enum { kMaxXstateBytes = 64 * 1024 }; /* far above any x86 XSAVE area (AMX: 11008 bytes) */

typedef long (*ptrace_fn)(int, pid_t, void*, void*);

static ptrace_fn real_ptrace(void) {
  static ptrace_fn fn;
  if (!fn) fn = (ptrace_fn)dlsym(RTLD_NEXT, "ptrace");
  return fn;
}

static unsigned char full_buf[kMaxXstateBytes]; /* UML's tracer is a single thread */

long ptrace(enum __ptrace_request request, ...) {
  va_list ap;
  va_start(ap, request);
  pid_t pid = va_arg(ap, pid_t);
  void* addr = va_arg(ap, void*);
  void* data = va_arg(ap, void*);
  va_end(ap);

  ptrace_fn next = real_ptrace();
  if (!next) {
    errno = ENOSYS;
    return -1;
  }
  if (request != PTRACE_SETREGSET || (unsigned long)addr != NT_X86_XSTATE || data == NULL) {
    return next((int)request, pid, addr, data);
  }
  long rc = next((int)request, pid, addr, data);
  if (rc == 0 || errno != EFAULT) return rc;

  struct iovec* given = (struct iovec*)data;
  struct iovec full = {full_buf, sizeof full_buf};
  if (next(PTRACE_GETREGSET, pid, (void*)(unsigned long)NT_X86_XSTATE, &full) != 0) return -1;
  if (given->iov_len >= full.iov_len) {
    errno = EFAULT; /* not the case this shim is for */
    return -1;
  }
  memcpy(full_buf, given->iov_base, given->iov_len);
  return next(PTRACE_SETREGSET, pid, (void*)(unsigned long)NT_X86_XSTATE, &full);
}
