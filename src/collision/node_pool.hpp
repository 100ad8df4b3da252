// Bullet's broadphase tree nodes from a pool of their own. Bullet allocates every btDbvtNode (88 bytes) by
// itself through btAlignedAlloc, between each grain's collision object (624 bytes) and proxy: a query's
// walk down the tree then meets a new cache line, and often a new page, at every node. Packed in their own
// slabs, neighbouring nodes (inserted one after the other, in the spatially sorted grain order) share lines
// and pages. The tree and its queries are unchanged: only where its nodes live.
#pragma once

namespace gd {

// Routes Bullet's aligned allocations of btDbvtNode's size to the pool, the others to malloc as Bullet's
// default allocator does (so that blocks from either are freed alike). Process-wide, installed once: later
// calls do nothing. Thread-safe.
void installDbvtNodePool();

// Whether `block` is a slot of the pool.
bool inDbvtNodePool(const void* block);

}  // namespace gd
