"""dlo-drake: dual-arm shape control of deformable linear objects on Drake."""
