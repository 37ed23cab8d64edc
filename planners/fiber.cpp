#include "planners/fiber.h"

#include <cstdint>

#if defined(__x86_64__)
// aerobatch_fiber_swap(void** save_sp, void* load_sp), System V AMD64: pushes the callee-saved
// registers and the two control words, stores rsp, loads the other stack's and pops the same.
asm(R"(
  .text
  .p2align 4
  .globl aerobatch_fiber_swap
  .hidden aerobatch_fiber_swap
  .type aerobatch_fiber_swap, @function
aerobatch_fiber_swap:
  pushq %rbp
  pushq %rbx
  pushq %r12
  pushq %r13
  pushq %r14
  pushq %r15
  subq $8, %rsp
  stmxcsr (%rsp)
  fnstcw 4(%rsp)
  movq %rsp, (%rdi)
  movq %rsi, %rsp
  ldmxcsr (%rsp)
  fldcw 4(%rsp)
  addq $8, %rsp
  popq %r15
  popq %r14
  popq %r13
  popq %r12
  popq %rbx
  popq %rbp
  ret
  .size aerobatch_fiber_swap, .-aerobatch_fiber_swap
  .section .note.GNU-stack, "", @progbits
  .text
)");
extern "C" void aerobatch_fiber_swap(void** save_sp, void* load_sp);
#endif

namespace aerobatch {

#if defined(__x86_64__)

void fiber_make(FiberContext* ctx, void* stack, size_t bytes, void (*entry)()) {
  // From the top, 16-byte aligned: entry()'s return address, then what aerobatch_fiber_swap pops
  // (the address it returns to, six registers, the control words). At entry rsp is then 8 past a
  // multiple of 16, as after a call. The return address is 0, and so is rbp, as in the ABI's
  // outermost frame: a backtrace or an unwinder stops there instead of walking on into whatever
  // lies above the stack (entry must not return: it would jump to 0).
  uintptr_t top = (reinterpret_cast<uintptr_t>(stack) + bytes) & ~uintptr_t(15);
  auto* slot = reinterpret_cast<uint64_t*>(top) - 1;
  *slot-- = 0;
  *slot-- = reinterpret_cast<uint64_t>(entry);
  for (int r = 0; r < 6; ++r) *slot-- = 0;  // rbp, rbx, r12 .. r15
  uint32_t mxcsr = 0;
  uint16_t fpu_cw = 0;
  asm volatile("stmxcsr %0" : "=m"(mxcsr));
  asm volatile("fnstcw %0" : "=m"(fpu_cw));
  *slot = uint64_t(mxcsr) | (uint64_t(fpu_cw) << 32);  // this thread's rounding and masks
  ctx->sp = slot;
}

void fiber_switch(FiberContext* from, const FiberContext* to) {
  aerobatch_fiber_swap(&from->sp, to->sp);
}

#else

void fiber_make(FiberContext* ctx, void* stack, size_t bytes, void (*entry)()) {
  getcontext(&ctx->uc);
  ctx->uc.uc_stack.ss_sp = stack;
  ctx->uc.uc_stack.ss_size = bytes;
  ctx->uc.uc_link = nullptr;
  makecontext(&ctx->uc, entry, 0);
}

void fiber_switch(FiberContext* from, const FiberContext* to) { swapcontext(&from->uc, &to->uc); }

#endif

}  // namespace aerobatch
