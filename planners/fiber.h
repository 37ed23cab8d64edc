// Fibers for the lockstep warp (planners/lockstep_warp.h): a context is a saved stack pointer,
// and a switch saves and restores only what the calling convention says a call preserves.
//
// glibc's swapcontext also saves and restores the signal mask, with a system call, and the
// lockstep warp switches at every collective of every lane: with it, 46 % of the emulation's time
// was system time and the whole was 27x what it is with the switch here (tests/test_plan_lockstep
// 77 s against 2.9 s). On x86-64 that switch is a dozen instructions (the callee-saved registers,
// the SSE and x87 control words); elsewhere it is ucontext's.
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
