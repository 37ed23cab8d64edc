// Fibers for the lockstep warp (planners/lockstep_warp.h): a context is a saved stack pointer,
// and a switch saves and restores only what the calling convention says a call preserves.
//
// glibc's swapcontext also saves and restores the signal mask with a system call at every
// switch, and the lockstep warp switches at every collective of every lane: that system call
// was about 45 % of its time. On x86-64 the switch here is a dozen instructions (the callee-saved
// registers, the SSE control word and the x87 control word); elsewhere it is ucontext's.
#pragma once

#include <cstddef>

#if !defined(__x86_64__)
#include <ucontext.h>
#endif

namespace aerobatch {

struct FiberContext {
#if defined(__x86_64__)
  void* sp = nullptr;  // the stack pointer, with the saved registers below it
#else
  ucontext_t uc{};
#endif
};

// Prepares *ctx so that switching to it runs entry() on the stack [stack, stack + bytes).
// entry must never return: it leaves by switching to another context.
void fiber_make(FiberContext* ctx, void* stack, size_t bytes, void (*entry)());

// Saves the running context in *from and resumes *to.
void fiber_switch(FiberContext* from, const FiberContext* to);

}  // namespace aerobatch
