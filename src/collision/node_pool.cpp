#include "collision/node_pool.hpp"

#include <BulletCollision/BroadphaseCollision/btDbvt.h>
#include <LinearMath/btAlignedAllocator.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <mutex>
#include <vector>

namespace gd {

namespace {

constexpr std::size_t kNodeBytes = sizeof(btDbvtNode);
constexpr std::size_t kSlotBytes = (kNodeBytes + 15) / 16 * 16;  // 16-byte aligned slots
// 6 MiB a slab: measured faster than 0.8 MiB slabs (the pair stage 0.86 of theirs; huge pages for the slabs
// made no difference).
constexpr std::size_t kSlabSlots = 65536;

struct NodePool {
  std::mutex mutex;
  std::vector<char*> slabs;  // sorted by address, never released (the pool lives as long as the process)
  char* next = nullptr;      // bump pointer in the newest slab
  char* end = nullptr;
  void* freeList = nullptr;  // freed slots, each holding the next

  bool owns(const void* p) const {  // under the mutex
    const char* c = static_cast<const char*>(p);
    auto it = std::upper_bound(slabs.begin(), slabs.end(), c, std::less<const char*>());
    return it != slabs.begin() && c < *(it - 1) + kSlabSlots * kSlotBytes;
  }
};

NodePool& pool() {
  static NodePool* p = new NodePool;  // never destroyed: Bullet may free nodes during static destruction
  return *p;
}

// Bullet's default aligned allocation (btAlignedAllocator.cpp): the block from malloc, its address stored
// just before the aligned pointer.
void* mallocAligned(std::size_t size, int alignment) {
  const std::size_t a = std::size_t(std::max(alignment, int(sizeof(void*))));
  char* real = static_cast<char*>(std::malloc(size + sizeof(void*) + a - 1));
  if (!real) return nullptr;
  const std::uintptr_t at = (std::uintptr_t(real) + sizeof(void*) + a - 1) & ~std::uintptr_t(a - 1);
  reinterpret_cast<void**>(at)[-1] = real;
  return reinterpret_cast<void*>(at);
}

void* allocate(std::size_t size, int alignment) {
  if (size != kNodeBytes || alignment > 16) return mallocAligned(size, alignment);
  NodePool& p = pool();
  std::lock_guard<std::mutex> lock(p.mutex);
  if (p.freeList) {
    void* slot = p.freeList;
    p.freeList = *static_cast<void**>(slot);
    return slot;
  }
  if (p.next == p.end) {
    char* slab = static_cast<char*>(std::aligned_alloc(64, kSlabSlots * kSlotBytes));
    if (!slab) return nullptr;
    p.slabs.insert(std::upper_bound(p.slabs.begin(), p.slabs.end(), slab, std::less<const char*>()), slab);
    p.next = slab, p.end = slab + kSlabSlots * kSlotBytes;
  }
  void* slot = p.next;
  p.next += kSlotBytes;
  return slot;
}

void release(void* block) {
  if (!block) return;
  NodePool& p = pool();
  {
    std::lock_guard<std::mutex> lock(p.mutex);
    if (p.owns(block)) {
      *static_cast<void**>(block) = p.freeList;
      p.freeList = block;
      return;
    }
  }
  std::free(static_cast<void**>(block)[-1]);  // mallocAligned's, or Bullet's default allocator's
}

}  // namespace

bool inDbvtNodePool(const void* block) {
  NodePool& p = pool();
  std::lock_guard<std::mutex> lock(p.mutex);
  return p.owns(block);
}

void installDbvtNodePool() {
  static std::once_flag once;
  std::call_once(once, [] { btAlignedAllocSetCustomAligned(allocate, release); });
}

}  // namespace gd
