"""Prototype (numpy) of the schemes measured for issue 13, against the MCX scenes.

Not the product: a research script whose numbers docs/Accuracy.md quotes ("Next steps").
It implements, on the 12 FCC directions: the exact collided source by face fluxes, the
similarity (transport) correction sigma_s* = sigma_s (1 - g), g* = 0 with the forward-scattered
light kept on the direct beam (phi = phi_d* + phi_m*), and the update schemes "mid" (this
project's midpoint iteration) and "qc" (the quadratic characteristic of Examples/analysis/
planewave.py). Usage (one scene; writes nothing but the printed line):
  PYTHONPATH=Testing/Reference python3 Examples/analysis/prototype_schemes.py albedo090 qc pos
"""
import numpy as np
import sys
import time

import mcx_scenes as ms
OFF=[]
for a in (1,-1):
  for b in (1,-1):
    OFF += [(a,b,0),(a,0,b),(0,a,b)]
OFF=np.array(OFF)
def shift(f,o,fill=0.0):
    """g[p]=f[p+o] (o=(ox,oy,oz)), arrays (z,y,x); outside -> fill"""
    g=np.full_like(f,fill)
    ox,oy,oz=o
    n=f.shape
    def sl(d,N):
        return (slice(max(0,-d),N-max(0,d)), slice(max(0,d),N-max(0,-d)))
    (zs,zd),(ys,yd),(xs,xd)=sl(oz,n[0]),sl(oy,n[1]),sl(ox,n[2])
    g[zs,ys,xs]=f[zd,yd,xd]
    return g
def inside(o,shape):
    m=np.ones(shape,bool)
    return shift(m,o,False)

def march_tau(st, light, pts_x, pts_y, pts_z, step=0.25):
    """optical depth from light to points through piecewise-constant voxels (nearest), domain [-.5,n-.5]"""
    n=st.shape[0]
    L=np.array(light,float)
    P=np.stack([pts_x,pts_y,pts_z],-1).reshape(-1,3)
    d=P-L; length=np.linalg.norm(d,axis=1)
    # clip to box
    lo=-0.5; hi=n-0.5
    t0=np.zeros(len(P)); t1=np.ones(len(P))
    for c in range(3):
        with np.errstate(divide='ignore',invalid='ignore'):
            ta=(lo-L[c])/d[:,c]; tb=(hi-L[c])/d[:,c]
        a=np.minimum(ta,tb); b=np.maximum(ta,tb)
        z=np.abs(d[:,c])<1e-12
        a[z]=-np.inf; b[z]=np.inf
        t0=np.maximum(t0,a); t1=np.minimum(t1,b)
    seg=np.clip(t1-t0,0,None)*length
    nst=np.maximum(1,np.ceil(seg/step).astype(int)).max()
    tau=np.zeros(len(P))
    for s in range(nst):
        t=t0+(s+0.5)/nst*(t1-t0)
        X=L+d*t[:,None]
        idx=np.clip(np.rint(X).astype(int),0,n-1)
        tau+=st[idx[:,2],idx[:,1],idx[:,0]]
    tau*=seg/nst
    return tau.reshape(pts_x.shape)

def box_length(light, X, Y, Z, n):
    """length of the segment light->point inside the domain box"""
    L=np.array(light,float)
    P=np.stack([X,Y,Z],-1)
    d=P-L; length=np.linalg.norm(d,axis=-1)
    lo=-0.5; hi=n-0.5
    t0=np.zeros(P.shape[:-1]); t1=np.ones(P.shape[:-1])
    for c in range(3):
        with np.errstate(divide='ignore',invalid='ignore'):
            ta=(lo-L[c])/d[...,c]; tb=(hi-L[c])/d[...,c]
        a=np.minimum(ta,tb); b=np.maximum(ta,tb)
        z=np.abs(d[...,c])<1e-12
        a=np.where(z,-np.inf,a); b=np.where(z,np.inf,b)
        t0=np.maximum(t0,a); t1=np.minimum(t1,b)
    return np.clip(t1-t0,0,None)*length

def rect_solid_angle(d,x1,x2,y1,y2):
    def F(x,y):
        return np.arctan(x*y/(d*np.sqrt(x*x+y*y+d*d)))
    return F(x2,y2)-F(x1,y2)-F(x2,y1)+F(x1,y1)

def collided(st, light, nsub=4, nnear=16, homog_tau=None):
    """collided power per cell (Phi0=1/(4pi) i.e. P=1) by face fluxes. returns C (z,y,x), escaped"""
    n=st.shape[0]
    L=np.array(light,float)
    fr=L+0.5-np.floor(L+0.5)
    L=np.where(np.abs(fr)<1e-5, L+2e-5, L)   # a light on a face plane: just inside the + cell
    P=1.0; Phi0=P/(4*np.pi)
    C=np.zeros(st.shape)
    esc=0.0
    for ax in range(3):
        # planes at c = i-0.5, i=0..n ; face cells over the other two axes
        o1,o2=[a for a in range(3) if a!=ax]
        c=np.arange(n+1)-0.5
        flux=np.zeros((n+1,n,n))  # [plane, u(o2 idx?), ...]
        for ns,sel in ((nsub,None),):
            pass
        # sub-patch centres
        u=np.arange(n); 
        for k in range(n+1):
            dpl=c[k]-L[ax]
            near = abs(dpl)<3
            m = nnear if near else nsub
            sub=(np.arange(m)+0.5)/m-0.5
            # face (a,b): o1 index a, o2 index b
            A=u[:,None,None,None]+sub[None,None,:,None]  # o1 coord of subcentre
            B=u[None,:,None,None]+sub[None,None,None,:]
            A=np.broadcast_to(A,(n,n,m,m)); B=np.broadcast_to(B,(n,n,m,m))
            x1=A-0.5/m-L[o1]; x2=A+0.5/m-L[o1]; y1=B-0.5/m-L[o2]; y2=B+0.5/m-L[o2]
            om=rect_solid_angle(dpl,x1,x2,y1,y2)
            X=[None]*3; X[ax]=np.full(A.shape,c[k]); X[o1]=A; X[o2]=B
            if homog_tau is not None:
                r=np.sqrt((X[0]-L[0])**2+(X[1]-L[1])**2+(X[2]-L[2])**2)
                tau=homog_tau(X[0],X[1],X[2])
            else:
                tau=march_tau(st,light,X[0],X[1],X[2])
            flux[k]=Phi0*(om*np.exp(-tau)).sum(axis=(2,3))  # indexed [a(o1), b(o2)]
        # flux[k] is +ax flux through plane k ; cell i gets flux[i]-flux[i+1]
        net=flux[:-1]-flux[1:]   # (n along ax, n o1, n o2)
        # place into (z,y,x)
        arr=np.moveaxis(net,[0,1,2],[2-ax,2-o1,2-o2])
        C+=arr
        esc+= -flux[0].sum()+flux[-1].sum()
    # light's cell
    li=np.floor(L+0.5).astype(int)
    if np.all((li>=0)&(li<n)):
        C[li[2],li[1],li[0]]+=P
    return C, esc

def moments(t):
    E=np.exp(-t)
    small=t<1e-2
    M0=np.where(small, t-t*t/2+t**3/6, 1-E)
    M1=np.where(small, t*t/2-t**3/3+t**4/8, 1-E*(1+t))
    M2=np.where(small, t**3/3-t**4/4+t**5/10, 2-E*(t*t+2*t+2))
    return E,M0,M1,M2

class Solver:
    def __init__(s, stS, aS, JQ, quad='qc'):
        s.st=stS; s.a=aS; s.JQ=JQ; s.shape=stS.shape; s.quad=quad; s.clamp='range'
        s.D=np.sqrt(2.0)
        s.pre=[]
        for e in range(12):
            o=OFF[e]
            hasq=inside(tuple(-o),s.shape); hasr=inside(tuple(o),s.shape)
            stq=shift(stS,tuple(-o)); str_=shift(stS,tuple(o))
            tq=np.where(hasq, s.D*(stq+stS)/2, s.D*stS/2)
            tr=np.where(hasr, s.D*(stS+str_)/2, 0.0)
            E,M0,M1,M2=moments(tq)
            # quadratic weights (nodes -tr, 0, tq)
            with np.errstate(divide='ignore',invalid='ignore'):
                Wp_q=(M2-(tq-tr)*M1-tq*tr*M0)/(-tq*tr)
                Wq_q=(M2+tr*M1)/(tq*(tq+tr))
                Wr_q=(M2-tq*M1)/(-tr*(-tr-tq))
                # linear through p and q
                Wp_lq=M0-M1/tq; Wq_lq=M1/tq
                # linear through p and r (extrapolated): J(t)=Jp+(Jp-Jr)*t/tr
                Wp_lr=M0+M1/tr; Wr_lr=-M1/tr
            useq = hasq & hasr & (tq>1e-7) & (tr>1e-7) & (quad=='qc')
            uselq= hasq & (tq>1e-7) & ~useq
            uselr= ~hasq & hasr & (tr>1e-7) & (quad!='sc')
            Wp=np.where(useq,Wp_q,np.where(uselq,Wp_lq,np.where(uselr,Wp_lr,M0)))
            Wq=np.where(useq,Wq_q,np.where(uselq,Wq_lq,0.0))
            Wr=np.where(useq,Wr_q,np.where(uselr,Wr_lr,0.0))
            s.pre.append((tuple(o),hasq,E,M0,np.nan_to_num(Wp),np.nan_to_num(Wq),np.nan_to_num(Wr)))
    def step(s,L):
        if s.quad=='mid':
            Lq=[shift(L[e],tuple(-x for x in s.pre[e][0])) for e in range(12)]
            M=0.5*(np.mean(Lq,axis=0)+L.mean(axis=0))
            out=np.empty_like(L)
            for e,(o,hasq,E,M0,Wp,Wq,Wr) in enumerate(s.pre):
                out[e]=E*Lq[e]+M0*(s.a*M+s.JQ)
            return out
        J=s.a*L.mean(axis=0)+s.JQ
        out=np.empty_like(L)
        for e,(o,hasq,E,M0,Wp,Wq,Wr) in enumerate(s.pre):
            mo=tuple(-x for x in o)
            Jq=shift(J,mo); Jr=shift(J,o); Lq=shift(L[e],mo)
            integ=Wp*J+Wq*Jq+Wr*Jr
            Je=np.where(hasq,Jq,np.maximum(0,J+(J-Jr)*0.5))
            lo=M0*np.minimum(J,Je); hi=M0*np.maximum(J,Je)
            if s.clamp=='range': integ=np.clip(integ,lo,hi)
            elif s.clamp=='pos': integ=np.maximum(integ,0)
            out[e]=E*Lq+integ
        return out
    def solve(s,L0=None,tol=1e-6,maxit=3000,verbose=False):
        L=np.zeros((12,)+s.shape) if L0 is None else L0
        for it in range(maxit):
            Ln=s.step(L)
            ch=np.abs(Ln-L).sum()/max(np.abs(Ln).sum(),1e-300)
            L=Ln
            if verbose and it%50==0: print(it,ch,flush=True)
            if ch<tol: break
        s.iters=it+1
        return L

def prepare(st,a,g,light,homog=False):
    n=st.shape[0]
    stS=st*(1-a*g); aS=np.divide(a*(1-g),1-a*g,out=np.zeros_like(a),where=(1-a*g)>0)
    if homog:
        s0=float(st.flat[0]); s1=float(stS.flat[0])
        ht =lambda x,y,z: s0*box_length(light,x,y,z,n)
        htS=lambda x,y,z: s1*box_length(light,x,y,z,n)
    else:
        ht =lambda x,y,z: march_tau(st,light,x,y,z)
        htS=lambda x,y,z: march_tau(stS,light,x,y,z)
    C,esc=collided(st,light,homog_tau=ht)
    if np.allclose(g,0): CS,escS=C,esc
    else: CS,escS=collided(stS,light,homog_tau=htS)
    phid=np.divide(C,st,out=np.zeros_like(C),where=st>0)     # cell-average direct (V=1)
    phidS=np.divide(CS,stS,out=np.zeros_like(C),where=stS>0)
    JQ=np.divide(aS*CS,stS*4*np.pi,out=np.zeros_like(C),where=stS>0)
    return dict(stS=stS,aS=aS,C=C,CS=CS,phid=phid,phidS=phidS,JQ=JQ,esc=esc)

def errors(phi, ref, light, st, a, rel_sem=None, mind=3.0):
    n=ref.shape[0]
    z,y,x=np.meshgrid(np.arange(n),np.arange(n),np.arange(n),indexing='ij')
    d=np.sqrt((x-light[0])**2+(y-light[1])**2+(z-light[2])**2)
    m=(d>=mind)&(st>0)
    l2=np.sqrt(((phi-ref)[m]**2).sum()/(ref[m]**2).sum())
    peak=ref[m].max()
    m6=m&(ref>=1e-6*peak)
    if rel_sem is not None: m6&=(rel_sem<0.02)
    mre=np.mean(np.abs(phi[m6]-ref[m6])/ref[m6])
    sa=st*(1-a)
    return l2, mre, (sa*phi).sum()


def run(name, quad, clamp):
    import os
    st,a,g,light,desc=ms.scene(name)
    ref=np.load(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'Testing', 'Data', 'MCX', name + '.npz'))
    homog=np.ptp(st)==0
    t=time.time(); pr=prepare(st,a,g,light,homog=homog); t1=time.time()-t
    S=Solver(pr['stS'],pr['aS'],pr['JQ'],quad=quad); S.clamp=clamp
    quad=quad+S.clamp
    t=time.time(); L=S.solve(tol=1e-6); t2=time.time()-t
    print('min L',L.min()); phim=L.sum(axis=0)*4*np.pi/12
    phi=pr['phid']+phim+(pr['phidS']-pr['phid'])
    rs=ref['rel_sem'].astype(float)
    l2,mre,ab=errors(phi,ref['fluence'].astype(float),light,st,a,rs)
    print(f"{name:16s} {quad} iters {S.iters} prep {t1:.1f}s solve {t2:.1f}s  L2 {l2*100:.1f}%  meanrel {mre*100:.1f}%  absorbed {ab:.4f} vs MCX {float(ref['absorbed']):.4f} ({(ab/float(ref['absorbed'])-1)*100:+.2f}%)")


if __name__ == "__main__":
    run(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else "qc", sys.argv[3] if len(sys.argv) > 3 else "pos")
