#!/usr/bin/env python3
"""The large synthetic capture of bench/direct_bench.cpp (10 x 10 probes at 1024 x 512, four sphere lights)
written to disk as half-float ZIP EXR with a manifest, so `probefield build` can be timed on it.

  python3 bench/write_large_capture.py OUT_DIR
"""
import json
import os
import sys

import numpy as np
import OpenImageIO as oiio

root = sys.argv[1]
os.makedirs(root + '/probes', exist_ok=True)
W,H,n=1024,512,10
lights=[((0,0,900),200,50),((-300,200,300),15,900),((250,-150,500),25,700),((100,350,700),30,600)]
r=np.arange(H)+.5; c=np.arange(W)+.5
th=np.pi*r/H; ph=np.pi*(1-2*c/W)
TH,PH=np.meshgrid(th,ph,indexing='ij')
d=np.stack([np.sin(TH)*np.cos(PH),np.sin(TH)*np.sin(PH),np.cos(TH)],-1)
probes=[]
for iy in range(n):
  for ix in range(n):
    o=np.array([-500+1000*ix/(n-1),-500+1000*iy/(n-1),0.0])
    v=0.2+0.15*d[...,2]+0.05*d[...,0]
    img=np.stack([v,0.9*v,0.8*v],-1).astype(np.float32)
    best=np.full((H,W),np.inf)
    for (cc,rad,L) in lights:
        oc=o-np.array(cc); b=d@oc; q=oc@oc-rad*rad; disc=b*b-q
        t=-b-np.sqrt(np.maximum(disc,0))
        m=(disc>=0)&(t>0)&(t<best)
        best[m]=t[m]; img[m]=L
    pid='p%d'%(iy*n+ix)
    spec=oiio.ImageSpec(W,H,3,oiio.HALF); spec.attribute('compression','zip')
    path='%s/probes/%s.exr'%(root,pid)
    out=oiio.ImageOutput.create(path); out.open(path,spec); out.write_image(img); out.close()
    probes.append({'id':pid,'position':o.tolist(),'image':'probes/%s.exr'%pid})
json.dump({'units':'mm','projection':'equirect','probes':probes},open(root+'/manifest.json','w'),indent=1)
