// ThreadSanitizer annotations (the TEGEL_TSAN build, .ci/run). Debian's libtbb is not built
// with -fsanitize=thread, so TSan sees neither the happens-before of a task's spawn (the
// caller's writes before parallel_for, read by the workers) nor of the join (the workers'
// writes, read after parallel_for returns), and reports both as races. tegel's fork and
// join points annotate them with __tsan_release / __tsan_acquire; races between tasks still
// show. Without TSan the macros are empty.
#pragma once

#if defined(__SANITIZE_THREAD__)
#define TEGEL_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define TEGEL_TSAN 1
#endif
#endif

#ifdef TEGEL_TSAN
extern "C" void __tsan_acquire(void* addr);
extern "C" void __tsan_release(void* addr);
#define TEGEL_TSAN_ACQUIRE(p) __tsan_acquire(static_cast<void*>(p))
#define TEGEL_TSAN_RELEASE(p) __tsan_release(static_cast<void*>(p))
#else
#define TEGEL_TSAN_ACQUIRE(p) ((void)0)
#define TEGEL_TSAN_RELEASE(p) ((void)0)
#endif
