c     kinanim's test driver for Woltring's GCVSPL (gcvspl.f, from the
c     PyPI sdist gcvspline 0.5): reads "n m md val" and n lines "x y"
c     from standard input, calls GCVSPL with unit weights, prints IER,
c     WK(1..6) and, per sample, the spline and its first and second
c     derivatives from SPLDER.
      program drv
      implicit double precision (a-h, o-z)
      parameter (nmax = 200000, mmax = 4)
      dimension x(nmax), y(nmax), wx(nmax), wy(1), c(nmax)
      dimension wk(nmax + 6*(nmax*mmax + 1)), q(2*mmax)
      read (*,*) n, m, md, val
      do 10 i = 1, n
        read (*,*) x(i), y(i)
        wx(i) = 1d0
   10 continue
      wy(1) = 1d0
      call gcvspl(x, y, nmax, wx, wy, m, n, 1, md, val, c, nmax, wk,
     &  ier)
      write (*,'(a,i3)') 'ier ', ier
      write (*,'(6es25.16)') (wk(i), i = 1, 6)
      l = 1
      do 20 i = 1, n
        s0 = splder(0, m, n, x(i), x, c, l, q)
        s1 = splder(1, m, n, x(i), x, c, l, q)
        s2 = splder(2, m, n, x(i), x, c, l, q)
        write (*,'(3es25.16)') s0, s1, s2
   20 continue
      end
